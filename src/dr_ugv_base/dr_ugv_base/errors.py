"""Errors of bad input, typed: where (``source``: a file, ``parameters``, an argument), which key (dotted,
``''`` for the input as a whole) and what is wrong, as fields; ``str()`` is the one line users read."""
from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ['InputError', 'strict_numerics', 'numerical_failure']


class InputError(ValueError):
    """``source: key: message`` (the key left out when empty)."""

    def __init__(self, source: object, key: str, message: str):
        self.source, self.key, self.message = str(source), key, message
        super().__init__(': '.join(part for part in (self.source, key, message) if part))

    def __reduce__(self):  # pickled as it was made (errors come back from Dask workers)
        return type(self), (self.source, self.key, self.message)

    def moved(self, source: object, prefix: str = ''):
        """The same error of the same class, said of ``source``, its key under ``prefix`` (``a.b``)."""
        key = '.'.join(part for part in (prefix, self.key) if part)
        return type(self)(source, key, self.message)


@contextmanager
def strict_numerics() -> Iterator[None]:
    """Within: numpy's floating-point warnings (overflow, invalid value, division by zero: RuntimeWarning)
    and scipy's "badly conditioned filter coefficients" are raised, not printed: a result they would have
    accompanied is not finite or not to be trusted. Callers turn them into one line
    (:func:`numerical_failure`). Not thread-safe (the warnings filter is the process's): the command line's
    main thread and a worker's task use it."""
    with warnings.catch_warnings():
        warnings.simplefilter('error', RuntimeWarning)
        warnings.filterwarnings('error', message='Badly conditioned filter coefficients')
        yield


def numerical_failure(warning: Warning) -> str:
    """The line for a computation :func:`strict_numerics` stopped."""
    return (f'a computation left the finite numbers ({warning}): an input is beyond what the models resolve '
            '(see the ranges in dr_ugv_base.limits)')
