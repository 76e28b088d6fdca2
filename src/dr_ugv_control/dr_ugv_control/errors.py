"""Errors of bad input, typed: where (``source``: a file, ``parameters``, an argument), which key (dotted,
``''`` for the input as a whole) and what is wrong, as fields; ``str()`` is the one line users read."""
from __future__ import annotations

__all__ = ['InputError']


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
