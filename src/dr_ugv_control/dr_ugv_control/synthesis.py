"""Controller synthesis: the fast G_R^T and the MBDR pair G1^{NT}, G2^T (paper sec. 2, [31]).

M is the closed loop the designer wants, M = G_R G_m / (1 + G_R G_m):

* continuous model and PID controller: M(s) with the continuous PID (ideal derivative), then
  M^T and M^{NT} by ZOH;
* otherwise (a discrete model or controller, Example 2): M^T from G_R^T and G_m^T, and M^{NT}
  by resampling M^T: the exact ZOH inverse (matrix logarithm, ``resample='log'``), or the exact
  N-period map of M^T under a held input (``resample='hold'``), which needs no logarithm.

G1^{NT} = 1 / (1 - M^{NT}); G2^T = M^T / G_m^T (model-matching) or
G2^T = G_R^T / (1 + G_R^T G_m^T) (ripple-free).
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy import linalg

from dr_ugv_base.errors import InputError, strict_numerics
from dr_ugv_control.blocks import DiscreteTF
from dr_ugv_control.controllers import Controllers
from dr_ugv_control.loopfile import DEFAULT_ND, PID, LoopSpec

__all__ = ['SynthesisError', 'Design', 'design', 'resample_zoh', 'pid_continuous', 'pid_discrete', 'zoh',
           'zoh_delayed', 'as_tf', 'discrete_tf']

# Pole-zero pairs closer than this (relative) are cancelled when simplifying a transfer function.
CANCEL_TOL = 1e-7


class SynthesisError(InputError):
    """The requested design does not exist or would be internally unstable."""


@dataclass(frozen=True)
class Design:
    """Everything a strategy or an analysis needs about one loop, as python-control TFs.

    GR, G2, model_T, plant_T, MT at period T; G1 and MNT at N*T. ``mbdr_problem``: why the MBDR pair
    cannot be used (G1, G2 and MNT are then None where they do not exist); the fast and IC loops do not
    need it, so only :meth:`require` of ``mbdr`` refuses it.
    """

    T: float
    N: int
    GR: ct.TransferFunction
    G1: ct.TransferFunction | None
    G2: ct.TransferFunction | None
    model_T: ct.TransferFunction
    plant_T: ct.TransferFunction
    MT: ct.TransferFunction
    MNT: ct.TransferFunction | None
    variant: str
    mbdr_problem: SynthesisError | None = None

    def require(self, strategy: str) -> Design:
        """This design, or the SynthesisError that keeps ``strategy`` from running on it."""
        if strategy == 'mbdr' and self.mbdr_problem is not None:
            raise self.mbdr_problem
        return self

    @property
    def controllers(self) -> Controllers:
        """The discrete controllers a strategy runs, as plain coefficients (no MBDR pair when unusable)."""
        usable = self.mbdr_problem is None
        return Controllers(self.T, self.N, self.variant, discrete_tf(self.GR), discrete_tf(self.model_T),
                           discrete_tf(self.G1) if usable else None, discrete_tf(self.G2) if usable else None)


def as_tf(sys: ct.LTI) -> ct.TransferFunction:
    """The SISO transfer function of ``sys`` with a monic denominator (den[0] = 1)."""
    num, den = _coeffs(sys)
    return ct.tf(num / den[0], den / den[0], sys.dt)


def discrete_tf(sys: ct.LTI) -> DiscreteTF:
    """The coefficients of a discrete SISO system (for :class:`~.blocks.DiscreteBlock`)."""
    if not ct.isdtime(sys, strict=True):
        raise ValueError('a discrete-time system (dt > 0) is needed')
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError('a SISO system is needed')
    num, den = _coeffs(sys)
    return DiscreteTF(tuple(num), tuple(den), float(sys.dt))


def zoh(sys: ct.LTI, period: float) -> ct.TransferFunction:
    """Exact zero-order-hold discretization of a continuous SISO system at ``period`` (s)."""
    return as_tf(ct.sample_system(ct.ss(sys), period, method='zoh'))


def zoh_delayed(num, den, period: float, delay: int = 0) -> ct.TransferFunction:
    """The exact ZOH discretization of the continuous num/den (descending powers of s) at ``period`` (s),
    times z^-delay: a process whose input arrives ``delay`` periods late."""
    g = zoh(ct.tf(num, den), period)
    num_z, den_z = _coeffs(g)
    return ct.tf(num_z, np.r_[den_z, np.zeros(delay)], period)


def pid_discrete(Kp: float, Ti: float, Td: float, T: float, Nd: float = math.inf) -> ct.TransferFunction:
    """The discrete PID of [49] at period T: the integral by forward differences, the derivative by
    backward differences, through its filter Td/Nd:

        G_R(z) = Kp [1 + (T/Ti) z^-1/(1 - z^-1) + Td/(T + Tf) (1 - z^-1)/(1 - b z^-1)],
        Tf = Td/Nd, b = Tf/(T + Tf).

    Without the filter (Nd = inf) it is the paper's (q0 + q1 z^-1 + q2 z^-2)/(1 - z^-1), q0 = Kp(1 + Td/T),
    q1 = -Kp(1 + 2 Td/T - T/Ti), q2 = Kp Td/T; with Kp = 6, Ti = 0.12, Td = 0, T = 0.1 it gives eq. 13,
    (6z - 1)/(z - 1). ``Ti = inf`` removes the integral action.
    """
    if Td == 0:
        return ct.tf([Kp, -Kp * (1 - T / Ti)], [1, -1], T)
    Tf = Td / Nd
    b, c = Tf / (T + Tf), Td / (T + Tf)
    # over (z - 1)(z - b): P (z - 1)(z - b) + I (T/Ti)(z - b) + D c (z - 1)^2, all times Kp
    num = Kp * np.polyadd(np.polyadd(np.polymul([1, -1], [1, -b]), np.polymul([T / Ti], [1, -b])),
                          c * np.polymul([1, -1], [1, -1]))
    return ct.tf(num, np.polymul([1, -1], [1, -b]), T)


def _tf_key(g: ct.TransferFunction) -> tuple:
    return tuple(np.atleast_1d(g.num[0][0]).tolist()), tuple(np.atleast_1d(g.den[0][0]).tolist()), g.dt


def _spec_key(spec: LoopSpec) -> tuple:
    """Everything a design depends on, by value (two wheels with one servo, a study's strategies on one
    draw, a scenario validated and then run: one design)."""
    controller = spec.controller if isinstance(spec.controller, PID) else _tf_key(spec.controller)
    return (spec.T, spec.N, _tf_key(spec.plant), _tf_key(spec.model), controller, spec.mbdr_variant,
            spec.mbdr_resample, spec.source)


# The designs made in this process, by their spec's value: a Design is immutable, so one serves every equal
# spec. Bounded: a study's points are drawn afresh.
_DESIGNS: OrderedDict[tuple, Design] = OrderedDict()
DESIGNS_KEPT = 256


def design(spec: LoopSpec) -> Design:
    """Synthesize G_R^T, G1^{NT} and G2^T for ``spec`` (paper sec. 2; eqs. 13-15 for the UGV), once per
    spec value in a process.

    A loop the validator let through but whose numbers still defeat the linear algebra (a badly scaled
    plant, say) is a SynthesisError, not a numpy traceback."""
    key = _spec_key(spec)
    if key in _DESIGNS:
        _DESIGNS.move_to_end(key)
        return _DESIGNS[key]
    made = _DESIGNS[key] = _checked_design(spec)
    if len(_DESIGNS) > DESIGNS_KEPT:
        _DESIGNS.popitem(last=False)
    return made


def _checked_design(spec: LoopSpec) -> Design:
    try:
        with np.errstate(over='raise', invalid='raise', divide='raise'), strict_numerics():
            return _design(spec)
    except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError, OverflowError, ValueError,
            RuntimeWarning, UserWarning) as err:
        # ValueError: python-control's, for a quotient whose denominator cancelled to zero; the warnings:
        # scipy's badly conditioned coefficients (strict_numerics)
        raise SynthesisError(spec.source, '', f'the design is numerically singular ({err}): check the '
                             'scale of the plant, model and controller') from None


def _design(spec: LoopSpec) -> Design:
    T, N = spec.T, spec.N
    model_T = _at_period(spec.model, T)
    plant_T = _at_period(spec.plant, T)
    pid = spec.controller if isinstance(spec.controller, PID) else None
    GR = pid_discrete(pid.Kp, pid.Ti, pid.Td, T, pid.Nd) if pid else as_tf(spec.controller)
    if pid and ct.isctime(spec.model, strict=True):
        M = _closed_loop(pid_continuous(pid), spec.model)
        MT, MNT = zoh(M, T), zoh(M, N * T)
    else:
        MT = _closed_loop(GR, model_T)
        try:
            MNT = resample_zoh(MT, N, spec.mbdr_resample)
        except SynthesisError as err:      # no M^NT: the fast and IC loops are designed all the same
            return Design(T, N, GR, None, None, model_T, plant_T, MT, None, spec.mbdr_variant,
                          err.moved(spec.source))
    num, den = _coeffs(MNT)
    G1 = _simplify(ct.tf(den, np.polysub(den, num), N * T))
    if spec.mbdr_variant == 'model-matching':
        G2 = _simplify(MT / model_T)
    else:
        G2 = _closed_loop(GR, model_T, through_plant=False)
    problem = _mbdr_problem(G2, spec)
    return Design(T, N, GR, None if problem else G1, None if problem else G2, model_T, plant_T, MT,
                  MNT, spec.mbdr_variant, problem)


def _mbdr_problem(G2: ct.TransferFunction, spec: LoopSpec) -> SynthesisError | None:
    """Why G2 cannot run: not proper (an ideal derivative on a plant of relative degree 1), or poles on or
    outside the unit circle (the MBDR loop would be internally unstable)."""
    num, den = _coeffs(G2)
    if len(np.trim_zeros(num, 'f')) > len(den):
        return SynthesisError(spec.source, 'controller.Nd', f'G2 ({spec.mbdr_variant}) is improper: the '
                              'ideal derivative (Nd: .inf) on a model of relative degree 1; give the PID a '
                              f'derivative filter (controller.Nd, e.g. {DEFAULT_ND:g})')
    unstable = [p for p in G2.poles() if abs(p) >= 1 - 1e-12]
    if unstable:
        poles = ', '.join(f'{p:.4g}' for p in unstable)
        return SynthesisError(spec.source, 'mbdr.variant', f'G2 ({spec.mbdr_variant}) has poles outside the '
                              f'open unit disc ({poles}): the MBDR loop would be internally unstable; use '
                              'mbdr.variant: ripple-free')
    return None


def pid_continuous(pid: PID) -> ct.TransferFunction:
    """G_R(s) = Kp (1 + 1/(Ti s) + Td s/(1 + s Tf)), Tf = Td/Nd (improper for Td > 0 and Nd = inf)."""
    Kp, Ti, Td = pid.Kp, pid.Ti, pid.Td
    Tf = Td / pid.Nd
    if math.isinf(Ti):
        num, den = ([Kp * (Tf + Td), Kp], [Tf, 1]) if Td else ([Kp], [1])
    else:
        num, den = [Kp * Ti * (Tf + Td), Kp * (Ti + Tf), Kp], [Ti * Tf, Ti, 0]
    return ct.tf(np.trim_zeros(num, 'f'), np.trim_zeros(den, 'f'))


def resample_zoh(sys_T: ct.LTI, N: int, method: str = 'log') -> ct.StateSpace:
    """The ZOH equivalent at N*T of a discrete system at T.

    ``log``: recover the continuous (A_c, B_c) with expm([[A_c, B_c], [0, 0]] T) = [[A, B], [0, 1]]
    (real principal matrix logarithm) and discretize again at N*T; refused when A has a real
    eigenvalue <= 0, where no real logarithm exists. ``hold``: the exact N-step map of the discrete
    system with its input held, x(k+N) = A^N x + (A^{N-1} + ... + I) B u. Both agree wherever
    ``log`` exists.
    """
    ss = ct.ss(sys_T)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))
    n = A.shape[0]
    phi = np.block([[A, B], [np.zeros((1, n)), np.ones((1, 1))]])
    if method == 'log':
        bad = [p for p in np.linalg.eigvals(A) if abs(p.imag) < 1e-12 and p.real <= 0]
        if bad:
            raise SynthesisError('', 'mbdr.resample', f'no continuous equivalent under ZOH: a pole at z = '
                                 f'{bad[0].real:.4g} has no real matrix logarithm; use mbdr.resample: hold')
        log_phi = linalg.logm(phi)
        phi_N = linalg.expm(np.real(log_phi) * N)
    elif method == 'hold':
        phi_N = np.linalg.matrix_power(phi, N)
    else:
        raise ValueError(f'resample method must be log or hold, got {method!r}')
    return ct.ss(phi_N[:n, :n], phi_N[:n, n:], C, D, N * float(ss.dt))


def _at_period(sys: ct.TransferFunction, T: float) -> ct.TransferFunction:
    return zoh(sys, T) if ct.isctime(sys, strict=True) else as_tf(sys)


def _closed_loop(C: ct.TransferFunction, P: ct.TransferFunction,
                 through_plant: bool = True) -> ct.TransferFunction:
    """C P / (1 + C P), or C / (1 + C P) when not ``through_plant``, by polynomials (C may be improper)."""
    nc, dc = _coeffs(C)
    n_p, d_p = _coeffs(P)
    num = np.polymul(nc, n_p) if through_plant else np.polymul(nc, d_p)
    return _simplify(ct.tf(num, np.polyadd(np.polymul(dc, d_p), np.polymul(nc, n_p)), C.dt))


def _coeffs(sys: ct.LTI) -> tuple[np.ndarray, np.ndarray]:
    tf = ct.tf(sys)
    return (np.atleast_1d(np.squeeze(tf.num[0][0])).astype(float),
            np.atleast_1d(np.squeeze(tf.den[0][0])).astype(float))


def _simplify(tf: ct.TransferFunction) -> ct.TransferFunction:
    """Cancel coincident poles and zeros and make the denominator monic."""
    return as_tf(ct.minreal(tf, tol=CANCEL_TOL, verbose=False))
