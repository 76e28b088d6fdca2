"""The discrete controllers of one wheel loop as plain coefficients, and their file.

:class:`Controllers` is all a strategy runs: G_R^T and the IC model G_m^T at T, and the MBDR pair G1^{NT}
and G2^T. The synthesis (:func:`.synthesis.design`, python-control) makes it; a *controllers file* holds it,
so that whoever has python-control designs once (``dr-ugv design --controllers-out F``, the scenario
runner) and a wheel_controller node that is given the file starts on numpy alone.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from dr_ugv_base.errors import InputError
from dr_ugv_base.yamlio import read_file, write_output
from dr_ugv_control.blocks import DiscreteTF

__all__ = ['Controllers', 'ControllersFileError', 'load_controllers', 'save_controllers']

_TFS = ('GR', 'model_T', 'G1', 'G2')
_VARIANTS = ('model-matching', 'ripple-free')


class ControllersFileError(InputError):
    """A controllers file that cannot be read, or is not what :func:`save_controllers` writes."""


@dataclass(frozen=True)
class Controllers:
    """G_R^T, G_m^T (IC model), G1^{NT} and G2^T of one loop at the fast period T (s) and ratio N; G1 and
    G2 are None when the MBDR pair of the design cannot be used (synthesis.Design.mbdr_problem)."""

    T: float
    N: int
    variant: str
    GR: DiscreteTF
    model_T: DiscreteTF
    G1: DiscreteTF | None
    G2: DiscreteTF | None

    def __post_init__(self):
        for key in _TFS:
            want = _period(key, self.T, self.N)
            tf = getattr(self, key)
            if tf is not None and not math.isclose(tf.dt, want, rel_tol=1e-12):
                raise ValueError(f'{key}: period {tf.dt} s, expected {want} s')

    def as_dict(self) -> dict[str, Any]:
        def coefficients(tf: DiscreteTF | None) -> dict | None:
            return None if tf is None else {'num': list(tf.num), 'den': list(tf.den)}
        return {'T': self.T, 'N': self.N, 'variant': self.variant,
                **{key: coefficients(getattr(self, key)) for key in _TFS}}


def _period(key: str, T: float, N: int) -> float:
    """The sampling period of ``key``: G1 runs at N T, the others at T."""
    return T * N if key == 'G1' else T


def save_controllers(controllers: Controllers, path: str | Path) -> None:
    """Write ``controllers`` as YAML (floats as Python's repr: they read back bit for bit)."""
    write_output(path, yaml.safe_dump(controllers.as_dict(), sort_keys=False))


def load_controllers(path: str | Path) -> Controllers:
    """Read a controllers file; every error is a :class:`ControllersFileError` naming the file and key."""
    data = read_file(path, ControllersFileError, 'controllers file')
    if not isinstance(data, dict):
        raise ControllersFileError(path, '', f'not a controllers file (a mapping with T, N, variant, '
                                   f'{", ".join(_TFS)})')
    missing = [k for k in ('T', 'N', 'variant', *_TFS) if k not in data]
    if missing:
        raise ControllersFileError(path, missing[0], 'missing')
    T, N, variant = data['T'], data['N'], data['variant']
    if isinstance(T, bool) or not isinstance(T, (int, float)) or not (math.isfinite(T) and T > 0):
        raise ControllersFileError(path, 'T', f'a period > 0 s, got {T!r}')
    if isinstance(N, bool) or not isinstance(N, int) or N < 1:
        raise ControllersFileError(path, 'N', f'an integer >= 1, got {N!r}')
    if variant not in _VARIANTS:
        raise ControllersFileError(path, 'variant', f'one of {", ".join(_VARIANTS)}, got {variant!r}')
    tfs = {}
    for key in _TFS:
        spec = data[key]
        if spec is None and key in ('G1', 'G2'):
            tfs[key] = None
            continue
        try:
            tfs[key] = DiscreteTF(tuple(spec['num']), tuple(spec['den']), _period(key, T, N))
        except (TypeError, KeyError, ValueError) as err:
            raise ControllersFileError(path, key, f'num and den, lists of numbers ({err})') from None
    return Controllers(float(T), N, variant, **tfs)
