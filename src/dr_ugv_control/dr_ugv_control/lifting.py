"""Discrete lifting of dual-rate systems and loops at the metaperiod T0 (paper sec. 3 and 5).

Two routes to the same lifted LTI model:

* **Periodic loop** (PeriodicSystems.jl ``psmrc2d``/``ps2ls`` style): a loop of SISO blocks at the
  fast period T with per-phase switches (eq. 1) and held signals as extra states is a periodic
  state space :class:`PeriodicSS` with N phases; :meth:`PeriodicSS.lift` composes its N one-step
  maps into one LTI system at T0 = N T. This is what the analysis uses (``loops.closed_loop``).
* **Kranc operators and block algebra** (eqs. 6-11): :func:`kranc_zoh` and :func:`kranc_dig`
  lift one operator between samplers; :func:`series`, :func:`parallel`, :func:`feedback` combine
  lifted operators at T0; :func:`ic_switch` is the χ1..χ4 construction of eq. 11.

Lifted signals stack one metaperiod: u_l(k) = [u(kT0), u(kT0 + Tu), ..., u(kT0 + (Nu-1) Tu)].
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import control as ct
import numpy as np

__all__ = ['PeriodError', 'Metaperiod', 'metaperiod', 'PeriodicSS', 'kranc_zoh', 'kranc_dig',
           'series', 'parallel', 'feedback', 'ic_switch', 'slow_sampler', 'spectral_radius']

MAX_MULTIPLICITY = 1000   # largest T0 / T_i accepted (guards against irrational period ratios)
RATIO_TOL = 1e-9          # relative tolerance when recognising a period ratio as rational


class PeriodError(ValueError):
    """Periods that are not positive rational multiples of each other, or not consistent."""


@dataclass(frozen=True)
class Metaperiod:
    """T0 = lcm of the periods, T = gcd (the base grid, s); counts[i] = T0 / periods[i] (eq. 3)."""

    T0: float
    T: float
    counts: tuple[int, ...]

    @property
    def steps(self) -> int:
        """Base periods T per metaperiod T0."""
        return round(self.T0 / self.T)


def metaperiod(*periods: float) -> Metaperiod:
    """lcm and gcd of rationally related periods (s), eq. 3; :class:`PeriodError` otherwise."""
    if not periods:
        raise PeriodError('no periods given')
    for p in periods:
        if not (isinstance(p, int | float) and math.isfinite(p) and p > 0):
            raise PeriodError(f'a sampling period must be a finite number > 0 s, got {p!r}')
    base = float(periods[0])
    ratios = []
    for p in periods:
        exact = p / base
        frac = Fraction(exact).limit_denominator(MAX_MULTIPLICITY)
        if abs(float(frac) - exact) > RATIO_TOL * exact:
            raise PeriodError(f'periods {base:g} s and {p:g} s are not rationally related '
                              f'(ratio {exact:.12g} is no fraction with denominator <= {MAX_MULTIPLICITY})')
        ratios.append(frac)
    lcm = Fraction(math.lcm(*(f.numerator for f in ratios)), math.gcd(*(f.denominator for f in ratios)))
    gcd = Fraction(math.gcd(*(f.numerator for f in ratios)), math.lcm(*(f.denominator for f in ratios)))
    counts = tuple(int(lcm / f) for f in ratios)
    if max(counts) > MAX_MULTIPLICITY or lcm / gcd > MAX_MULTIPLICITY:
        raise PeriodError(f'periods {", ".join(f"{p:g}" for p in periods)} s give a metaperiod of '
                          f'{int(lcm / gcd)} base periods (more than {MAX_MULTIPLICITY})')
    return Metaperiod(base * float(lcm), base * float(gcd), counts)


@dataclass(frozen=True)
class PeriodicSS:
    """x(k+1) = A[i] x(k) + B[i] w(k), z(k) = C[i] x(k) + D[i] w(k), i = k mod N, at period T (s).

    A: (N, n, n), B: (N, n, nw), C: (N, nz, n), D: (N, nz, nw).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    T: float

    @property
    def N(self) -> int:
        return self.A.shape[0]

    def select(self, inputs: list[int] | None = None, outputs: list[int] | None = None) -> PeriodicSS:
        """The periodic system from the chosen inputs to the chosen outputs (indices)."""
        wi = slice(None) if inputs is None else list(inputs)
        zo = slice(None) if outputs is None else list(outputs)
        return PeriodicSS(self.A, self.B[:, :, wi], self.C[:, zo, :], self.D[:, zo][:, :, wi], self.T)

    def monodromy(self) -> np.ndarray:
        """A[N-1] ... A[1] A[0]: the state map over one metaperiod."""
        phi = np.eye(self.A.shape[1])
        for Ai in self.A:
            phi = Ai @ phi
        return phi

    def lift(self) -> ct.StateSpace:
        """The LTI system at T0 = N T from w_l = [w(kN); ...; w(kN+N-1)] to z_l (time-major stacking).

        C_l block i = C[i] Φ(i), D_l block (i, j) = C[i] A[i-1]...A[j+1] B[j] for j < i, D[i] for
        j = i; B_l block j = A[N-1]...A[j+1] B[j]; A_l = Φ(N) (the repeated substitution of eq. 6).
        """
        N, n, nw = self.B.shape
        nz = self.C.shape[1]
        phi = np.eye(n)
        gam = np.zeros((n, N * nw))
        Cl = np.zeros((N * nz, n))
        Dl = np.zeros((N * nz, N * nw))
        for i in range(N):
            rows = slice(i * nz, (i + 1) * nz)
            cols = slice(i * nw, (i + 1) * nw)
            Cl[rows] = self.C[i] @ phi
            Dl[rows] = self.C[i] @ gam
            Dl[rows, cols] += self.D[i]
            phi = self.A[i] @ phi
            gam = self.A[i] @ gam
            gam[:, cols] += self.B[i]
        return ct.ss(phi, gam, Cl, Dl, self.N * self.T)

    def simulate(self, w: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """z(k), k = 0..K-1, for w of shape (K, nw) or (K, nw, F) (real or complex), phase 0 at k = 0."""
        w = np.asarray(w)
        x = np.zeros((self.A.shape[1],) + w.shape[2:], dtype=np.result_type(w, float))
        if x0 is not None:
            x = x + np.asarray(x0).reshape(x.shape[:1] + (1,) * (x.ndim - 1))
        z = np.empty((w.shape[0], self.C.shape[1]) + w.shape[2:], dtype=x.dtype)
        for k in range(w.shape[0]):
            i = k % self.N
            z[k] = self.C[i] @ x + self.D[i] @ w[k]
            x = self.A[i] @ x + self.B[i] @ w[k]
        return z


def spectral_radius(sys: ct.StateSpace | PeriodicSS) -> float:
    """max |eig| of the (lifted) state matrix; the loop is stable iff it is < 1."""
    A = sys.monodromy() if isinstance(sys, PeriodicSS) else np.asarray(sys.A)
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


def _siso_ss(G: ct.LTI) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if G.ninputs != 1 or G.noutputs != 1:
        raise ValueError('the Kranc operators are implemented for SISO operators')
    ss = ct.ss(G)
    return tuple(np.atleast_2d(np.asarray(m, dtype=float)) for m in (ss.A, ss.B, ss.C, ss.D))


def _lift_operator(G: ct.LTI, Tu: float, Ty: float, held: bool, T0: float | None) -> ct.StateSpace:
    """Shared body of eqs. 6-8: step the operator on its grid h over one metaperiod."""
    periods = (Tu, Ty) if T0 is None else (Tu, Ty, T0)
    if ct.isctime(G, strict=True):
        if not held:
            raise PeriodError('kranc_dig needs a discrete operator (dt > 0), got a continuous one')
        mp = metaperiod(*periods)
        h = mp.T
        A, B, C, D = _siso_ss(ct.sample_system(ct.ss(G), h, method='zoh'))
    else:
        if G.dt is None or G.dt is True:
            raise PeriodError('the operator has no sampling period (dt=True); give it a dt')
        h = float(G.dt)
        mp = metaperiod(*periods, h)
        if mp.T < h * (1 - RATIO_TOL):
            raise PeriodError(f'the operator runs at {h:g} s, which does not divide Tu = {Tu:g} s '
                              f'and Ty = {Ty:g} s')
        A, B, C, D = _siso_ss(G)
    if T0 is not None and not math.isclose(mp.T0, T0, rel_tol=RATIO_TOL):
        raise PeriodError(f'T0 = {T0:g} s is not a common multiple of Tu = {Tu:g} s and Ty = {Ty:g} s')
    L = round(mp.T0 / h)
    hu, hy = round(Tu / h), round(Ty / h)
    Nu, Ny = L // hu, L // hy
    n = A.shape[0]
    phi, gam = np.eye(n), np.zeros((n, Nu))
    Cl, Dl = np.zeros((Ny, n)), np.zeros((Ny, Nu))
    for s in range(L):
        p = s // hu
        e = np.zeros((1, Nu))
        if held or s % hu == 0:          # eq. 7: held over Tu; eq. 8: a value at s = p hu, else 0
            e[0, p] = 1.0
        if s % hy == 0:
            Cl[s // hy] = C @ phi
            Dl[s // hy] = C @ gam + D @ e
        phi, gam = A @ phi, A @ gam + B @ e
    return ct.ss(phi, gam, Cl, Dl, mp.T0)


def kranc_zoh(G: ct.LTI, Tu: float, Ty: float, T0: float | None = None) -> ct.StateSpace:
    """K_ZOH G^{Nu,Ny}: G behind a zero-order hold updated every Tu (s), sampled every Ty (s) (eqs. 6-7).

    G is continuous (ZOH-discretized at the gcd period) or discrete with a dt that divides Tu and Ty
    (its input is then held for Tu / dt samples). Returns an Ny x Nu system at the metaperiod T0
    (default lcm(Tu, Ty); any common multiple), Nu = T0/Tu, Ny = T0/Ty.
    """
    return _lift_operator(G, Tu, Ty, True, T0)


def kranc_dig(G: ct.LTI, Tu: float, Ty: float, T0: float | None = None) -> ct.StateSpace:
    """K_DIG G^{Nu,Ny}: a discrete G whose input arrives every Tu (zero in between), read every Ty (eq. 8).

    G.dt must divide Tu and Ty. Returns an Ny x Nu system at T0 (default lcm(Tu, Ty)).
    """
    return _lift_operator(G, Tu, Ty, False, T0)


def slow_sampler(N: int, T: float) -> ct.StateSpace:
    """The sampler from the fast grid T to the slow grid N T, lifted: the 1 x N gain [1 0 ... 0]."""
    return kranc_dig(ct.tf([1.0], [1.0], T), T, N * T)


def _check_dt(*systems: ct.StateSpace) -> None:
    dts = [float(s.dt) for s in systems]
    if any(not math.isclose(dt, dts[0], rel_tol=RATIO_TOL) for dt in dts):
        raise PeriodError(f'lifted systems at different metaperiods: {", ".join(f"{d:g}" for d in dts)} s')


def _at(sys: ct.LTI, dt: float) -> ct.StateSpace:
    ss = ct.ss(sys)
    return ct.ss(ss.A, ss.B, ss.C, ss.D, dt)


def series(*systems: ct.StateSpace) -> ct.StateSpace:
    """The lifted product systems[-1] x ... x systems[0] (signal flows left to right), eqs. 9-10."""
    _check_dt(*systems)
    out = _at(systems[0], float(systems[0].dt))
    for s in systems[1:]:
        if s.ninputs != out.noutputs:
            raise ValueError(f'series: {out.noutputs} outputs feed a block with {s.ninputs} inputs')
        out = ct.series(out, _at(s, float(out.dt)))
    return out


def parallel(*systems: ct.StateSpace) -> ct.StateSpace:
    """The sum of lifted systems of equal size."""
    _check_dt(*systems)
    out = _at(systems[0], float(systems[0].dt))
    for s in systems[1:]:
        out = ct.parallel(out, _at(s, float(out.dt)))
    return out


def feedback(forward: ct.StateSpace, back: ct.StateSpace) -> ct.StateSpace:
    """forward (I + back forward)^{-1}: negative feedback around lifted systems (eqs. 9-10)."""
    _check_dt(forward, back)
    if back.ninputs != forward.noutputs or back.noutputs != forward.ninputs:
        raise ValueError(f'feedback: a {forward.noutputs}x{forward.ninputs} forward path needs a '
                         f'{forward.ninputs}x{forward.noutputs} return path, got '
                         f'{back.noutputs}x{back.ninputs}')
    return ct.feedback(_at(forward, float(forward.dt)), _at(back, float(forward.dt)), sign=-1)


def ic_switch(real: ct.StateSpace, model: ct.StateSpace) -> ct.StateSpace:
    """K̃_ZOH G_p^{N,N} of eq. 11: sample 0 of each metaperiod from the real plant, the others from the model.

    ``real`` and ``model`` are lifted N x N plants driven by the same u_l. With χ1 = diag(I, 0),
    χ2 = diag(0, I) the state is [x_r; x_m] with A_t = χ1 diag(A_r, A_m) + χ2 diag(A_r, A_m)
    (block diagonal), B_t = [B_r; B_m]; χ3 = diag(1, 0, ..., 0), χ4 = I - χ3 select the outputs:
    C_t = [χ3 C_r, χ4 C_m], D_t = χ3 D_r + χ4 D_m.
    """
    _check_dt(real, model)
    N = real.noutputs
    if (real.ninputs, model.ninputs, model.noutputs) != (N, N, N):
        raise ValueError('ic_switch needs two N x N lifted plants')
    nr, nm = real.nstates, model.nstates
    chi1 = np.diag(np.r_[np.ones(nr), np.zeros(nm)])
    chi2 = np.eye(nr + nm) - chi1
    chi3 = np.zeros((N, N))
    chi3[0, 0] = 1.0
    chi4 = np.eye(N) - chi3
    Ablk = np.block([[real.A, np.zeros((nr, nm))], [np.zeros((nm, nr)), model.A]])
    At = chi1 @ Ablk + chi2 @ Ablk
    Bt = np.vstack([real.B, model.B])
    Ct = np.hstack([chi3 @ real.C, chi4 @ model.C])
    Dt = chi3 @ real.D + chi4 @ model.D
    return ct.ss(At, Bt, Ct, Dt, float(real.dt))
