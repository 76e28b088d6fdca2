"""Loop files: one dual-rate control problem in YAML, validated into a :class:`LoopSpec`.

Transfer functions are ``{num: [...], den: [...]}`` in descending powers (python-control order),
continuous unless ``dt`` is given (then ``dt`` must equal ``T``)::

    T: 0.1                                   # fast (control) period, s
    N: 3                                     # output measured every N*T
    plant: {num: [0.1276], den: [0.1235, 1]} # the real process
    model: {num: [0.2], den: [0.2, 1]}       # the designer's model (defaults to plant)
    controller: {kind: pid, Kp: 6, Ti: 0.12, Td: 0}   # or {num, den, dt}: a discrete G_R^T
    mbdr: {variant: model-matching}          # or ripple-free; resample: log (default) | hold

Nothing is evaluated: every value must be a plain YAML number or list of numbers. Every error is
one line that names the file and the key.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dr_ugv_base.errors import InputError
from dr_ugv_base.limits import COEFFICIENT, KP, ND, PERIOD_S, RATIO_N, TD_S, TI_S, finite_number, within
from dr_ugv_base.yamlio import read_file

if TYPE_CHECKING:
    import control as ct

__all__ = ['LoopFileError', 'PID', 'LoopSpec', 'load_loop', 'parse_loop', 'parse_tf']

MBDR_VARIANTS = ('model-matching', 'ripple-free')
RESAMPLE_METHODS = ('log', 'hold')
TOP_KEYS = {'T', 'N', 'plant', 'model', 'controller', 'mbdr'}


class LoopFileError(InputError):
    """A loop file that cannot be used: its source, the key, the message."""


# The derivative filter's default: the derivative term acts through 1/(1 + s Td/Nd), gain limited to Nd.
DEFAULT_ND = 10.0


@dataclass(frozen=True)
class PID:
    """PID u = Kp [e + (1/Ti) ∫ e dt + Td s/(1 + s Td/Nd) e]: Ti = inf, no integral action; the derivative
    through a first-order filter of time constant Td/Nd (Nd = inf: the ideal derivative of the paper's
    Example 1, which only a plant of relative degree 2 or more keeps proper)."""

    Kp: float
    Ti: float = math.inf
    Td: float = 0.0
    Nd: float = DEFAULT_ND


@dataclass(frozen=True)
class LoopSpec:
    """A validated loop file. ``controller`` is a :class:`PID` or a discrete TF at ``T``."""

    T: float
    N: int
    plant: ct.TransferFunction
    model: ct.TransferFunction
    controller: PID | ct.TransferFunction
    mbdr_variant: str = 'model-matching'
    mbdr_resample: str = 'log'
    source: str = '<loop>'


def load_loop(path: str | Path) -> LoopSpec:
    """Read and validate a loop file."""
    return parse_loop(read_file(path, LoopFileError, 'loop file'), str(path))


def parse_loop(data: Any, source: str = '<loop>') -> LoopSpec:
    """Validate a loop description already parsed from YAML."""
    def fail(key: str, msg: str) -> LoopFileError:
        return LoopFileError(source, key, msg)

    if not isinstance(data, dict):
        raise LoopFileError(source, '', 'the loop file must be a mapping of keys')
    unknown = sorted(set(map(str, data)) - TOP_KEYS)
    if unknown:
        raise fail(unknown[0], f'unknown key (expected {", ".join(sorted(TOP_KEYS))})')
    def required(key: str) -> Any:
        if key not in data:
            raise fail(key, 'missing')
        return data[key]

    T = _number(required('T'), 'T', fail)
    if not within(T, PERIOD_S):
        raise fail('T', f'the fast period must be in [{PERIOD_S[0]:g}, {PERIOD_S[1]:g}] s, got {T}')
    N = required('N')
    if isinstance(N, bool) or not isinstance(N, int) or not within(N, RATIO_N):
        raise fail('N', f'must be an integer in [{RATIO_N[0]}, {RATIO_N[1]}], got {N!r}')
    plant = parse_tf(required('plant'), 'plant', T, fail, strictly_proper=True)
    model = parse_tf(data['model'], 'model', T, fail, strictly_proper=True) if 'model' in data else plant
    controller = _controller(required('controller'), T, fail)
    variant, resample = _mbdr(data.get('mbdr', {}), fail)
    return LoopSpec(T, N, plant, model, controller, variant, resample, source)


def parse_tf(spec: Any, key: str, T: float, fail, strictly_proper: bool = False) -> ct.TransferFunction:
    """``{num, den[, dt]}`` to a python-control TF; discrete ones must run at period T."""
    if not isinstance(spec, dict):
        raise fail(key, 'must be a mapping {num: [...], den: [...]} (dt: for a discrete TF)')
    extra = sorted(set(map(str, spec)) - {'num', 'den', 'dt'})
    if extra:
        raise fail(f'{key}.{extra[0]}', 'unknown key (expected num, den, dt)')
    for part in ('num', 'den'):
        if part not in spec:
            raise fail(f'{key}.{part}', 'missing')
    num = np.trim_zeros(_coefficients(spec['num'], f'{key}.num', fail), 'f')
    den = _coefficients(spec['den'], f'{key}.den', fail)
    if den[0] == 0:
        raise fail(f'{key}.den', 'the leading coefficient must be nonzero')
    if num.size == 0:
        raise fail(f'{key}.num', 'the transfer function is zero')
    if num.size > den.size:
        raise fail(key, 'improper transfer function (numerator degree above denominator degree)')
    for part, coefficients in (('num', num), ('den', den)):
        # a dynamic range beyond 1e18 is beyond what the design's double-precision algebra resolves
        with np.errstate(over='ignore', under='ignore'):
            scaled = np.abs(coefficients / den[0])
        if scaled.max() > COEFFICIENT or 0 < scaled[scaled > 0].min() < 1 / COEFFICIENT:
            raise fail(f'{key}.{part}', f'a coefficient over the leading denominator one is outside '
                                        f'[{1 / COEFFICIENT:g}, {COEFFICIENT:g}] in magnitude (or 0): '
                                        'rescale the transfer function')
    if strictly_proper and num.size == den.size:
        raise fail(key, 'must be strictly proper (deg num < deg den): the output at kT may not depend '
                        'on the input at kT')
    dt = 0
    if 'dt' in spec:
        dt = _number(spec['dt'], f'{key}.dt', fail)
        if not math.isclose(dt, T, rel_tol=1e-12):
            raise fail(f'{key}.dt', f'a discrete transfer function must run at the fast period T = {T}, '
                                    f'got {dt}')
        dt = T
    import control as ct  # here: the module's defaults and errors load without python-control's second
    return ct.tf(num, den, dt)


def _controller(spec: Any, T: float, fail) -> PID | ct.TransferFunction:
    if not isinstance(spec, dict):
        raise fail('controller', 'must be a mapping: {kind: pid, Kp, Ti, Td} or {num, den, dt}')
    if spec.get('kind') == 'pid':
        extra = sorted(set(map(str, spec)) - {'kind', 'Kp', 'Ti', 'Td', 'Nd'})
        if extra:
            raise fail(f'controller.{extra[0]}', 'unknown key (expected kind, Kp, Ti, Td, Nd)')
        if 'Kp' not in spec:
            raise fail('controller.Kp', 'missing')
        Kp = _number(spec['Kp'], 'controller.Kp', fail)
        Ti = _number(spec.get('Ti', math.inf), 'controller.Ti', fail, allow_inf=True)
        Td = _number(spec.get('Td', 0.0), 'controller.Td', fail)
        if not abs(Kp) <= KP or 0 < abs(Kp) < 1 / KP:
            raise fail('controller.Kp', f'must be 0 or of a magnitude in [{1 / KP:g}, {KP:g}], got {Kp}')
        if not within(Ti, TI_S):
            raise fail('controller.Ti', f'must be in [{TI_S[0]:g}, inf] s (.inf for no integral action), '
                                        f'got {Ti}')
        if not within(Td, TD_S):
            raise fail('controller.Td', f'must be in [{TD_S[0]:g}, {TD_S[1]:g}] s, got {Td}')
        Nd = _number(spec.get('Nd', DEFAULT_ND), 'controller.Nd', fail, allow_inf=True)
        if not within(Nd, ND, low_open=True):
            raise fail('controller.Nd', f'must be > 0 (the derivative filter; .inf: none), got {Nd}')
        return PID(Kp, Ti, Td, Nd)
    if 'kind' in spec:
        raise fail('controller.kind', f'unknown controller kind {spec["kind"]!r} (expected pid)')
    if 'dt' not in spec:
        raise fail('controller.dt', 'missing: a {num, den} controller is the discrete G_R^T at period T')
    return parse_tf(spec, 'controller', T, fail)


def _mbdr(spec: Any, fail) -> tuple[str, str]:
    if not isinstance(spec, dict):
        raise fail('mbdr', 'must be a mapping {variant: ..., resample: ...}')
    extra = sorted(set(map(str, spec)) - {'variant', 'resample'})
    if extra:
        raise fail(f'mbdr.{extra[0]}', 'unknown key (expected variant, resample)')
    variant = spec.get('variant', 'model-matching')
    if variant not in MBDR_VARIANTS:
        raise fail('mbdr.variant', f'must be one of {", ".join(MBDR_VARIANTS)}, got {variant!r}')
    resample = spec.get('resample', 'log')
    if resample not in RESAMPLE_METHODS:
        raise fail('mbdr.resample', f'must be one of {", ".join(RESAMPLE_METHODS)}, got {resample!r}')
    return variant, resample


def _number(value: Any, key: str, fail, allow_inf: bool = False) -> float:
    try:
        return finite_number(value, allow_inf)
    except ValueError as exc:
        raise fail(key, str(exc)) from None


def _coefficients(value: Any, key: str, fail) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise fail(key, 'must be a non-empty list of numbers')
    return np.array([_number(c, f'{key}[{i}]', fail) for i, c in enumerate(value)], dtype=float)
