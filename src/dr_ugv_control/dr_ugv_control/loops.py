"""The closed loops of the fast, IC and MBDR strategies as lifted LTI systems at T0 = N T (sec. 5).

:func:`periodic_loop` builds each loop once as a periodic state space at the fast period T
(:class:`LoopBuilder`: SISO blocks, sums and the λ switch of eq. 1; a block clocked on the slow
grid keeps its output in an extra hold state, as PeriodicSystems.jl ``psmrc2d`` does); the
lifted model, the frequency response and the stability verdict all come from it.
:func:`lifted_loop_algebra` builds the same lifted loops from the Kranc operators and the block
algebra of eqs. 9-11, as the paper does (Figs. 6-9); the tests check that both agree.

Exogenous inputs of every loop: r(kT) (reference) and d(kT) (output disturbance); outputs:
y(kT) = plant output + d(kT), and the command u(kT).
"""
from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from dr_ugv_control import lifting as lf
from dr_ugv_control.names import ANALYSIS_STRATEGIES

__all__ = ['ANALYSIS_STRATEGIES', 'LoopParts', 'LoopBuilder', 'periodic_loop', 'closed_loop',
           'lifted_loop_algebra', 'loop_parts']

INPUTS = ('r', 'd')
OUTPUTS = ('y', 'u')


@dataclass(frozen=True)
class LoopParts:
    """The blocks of one loop: plant and model (continuous, or discrete at T), G_R^T, G1^{NT}, G2^T."""

    T: float
    N: int
    plant: ct.LTI
    model: ct.LTI
    GR: ct.LTI
    G1: ct.LTI
    G2: ct.LTI


def loop_parts(design, plant: str | ct.LTI = 'real', gain: float = 1.0) -> LoopParts:
    """LoopParts from a ``synthesis.Design``; plant 'real', 'model' (nominal) or an LTI at T.

    ``gain`` scales the controller: G_R for fast and IC, G1 for MBDR (the QFT gain scan).
    """
    if isinstance(plant, str):
        if plant not in ('real', 'model'):
            raise ValueError(f"plant must be 'real', 'model' or an LTI system, got {plant!r}")
        plant = design.plant_T if plant == 'real' else design.model_T
    return LoopParts(design.T, design.N, plant, design.model_T, gain * design.GR, gain * design.G1,
                     design.G2)


class LoopBuilder:
    """A linear loop at the fast period T with N phases, solved per phase into a :class:`PeriodicSS`.

    Signals are named scalars; each phase i solves s = E_x x + E_w w + E_s s for the signals and
    steps x(k+1) = A_x x + A_s s.
    """

    def __init__(self, T: float, N: int, inputs: tuple[str, ...] = INPUTS):
        self.T, self.N, self.inputs = T, N, inputs
        self.signals: list[str] = []
        self._blocks: list[tuple] = []      # (A, B, C, D, inp, out, clock, first state)
        self._links: list[tuple] = []       # (out, source, coefficient per phase)
        self.nx = 0

    def _signal(self, name: str) -> str:
        if name not in self.inputs and name not in self.signals:
            self.signals.append(name)
        return name

    def block(self, sys: ct.LTI, inp: str, out: str, clock: np.ndarray | None = None) -> None:
        """out = sys(inp). ``clock[i]``: the block runs at phase i; between runs out holds its last value."""
        A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in
                      (ct.ss(sys).A, ct.ss(sys).B, ct.ss(sys).C, ct.ss(sys).D))
        clock = np.ones(self.N, bool) if clock is None else np.asarray(clock, bool)
        extra = 0 if clock.all() else 1     # the hold state of a slow block
        self._blocks.append((A, B, C, D, self._signal(inp), self._signal(out), clock, self.nx))
        self.nx += A.shape[0] + extra

    def sum(self, out: str, terms: dict[str, float]) -> None:
        """out = Σ coefficient x signal."""
        for src, c in terms.items():
            self._links.append((self._signal(out), self._signal(src), np.full(self.N, float(c))))

    def switch(self, out: str, on: str, off: str, clock: np.ndarray) -> None:
        """out = on at the phases where clock is true, off elsewhere (the λ of eq. 1)."""
        clock = np.asarray(clock, float)
        self._links.append((self._signal(out), self._signal(on), clock))
        self._links.append((out, self._signal(off), 1.0 - clock))

    def build(self, outputs: tuple[str, ...] = OUTPUTS) -> lf.PeriodicSS:
        ns, nw, nx, N = len(self.signals), len(self.inputs), self.nx, self.N
        idx = {name: j for j, name in enumerate(self.signals)}
        A, B = np.zeros((N, nx, nx)), np.zeros((N, nx, nw))
        C, D = np.zeros((N, len(outputs), nx)), np.zeros((N, len(outputs), nw))
        sel = np.zeros((len(outputs), ns))
        for j, name in enumerate(outputs):
            sel[j, idx[name]] = 1.0
        for i in range(N):
            Ex, Ew, Es = np.zeros((ns, nx)), np.zeros((ns, nw)), np.zeros((ns, ns))
            Ax, As = np.zeros((nx, nx)), np.zeros((nx, ns))
            for out, src, coef in self._links:
                if src in self.inputs:
                    Ew[idx[out], self.inputs.index(src)] += coef[i]
                else:
                    Es[idx[out], idx[src]] += coef[i]
            for Ab, Bb, Cb, Db, inp, out, clock, x0 in self._blocks:
                xs = slice(x0, x0 + Ab.shape[0])
                o = idx[out]
                held = not clock.all()
                if clock[i]:
                    Ex[o, xs] = Cb[0]
                    Es[o, idx[inp]] += Db[0, 0]
                    Ax[xs, xs] = Ab
                    As[xs, idx[inp]] = Bb[:, 0]
                else:
                    Ex[o, xs.stop] = 1.0            # out = the held value
                    Ax[xs, xs] = np.eye(Ab.shape[0])
                if held:
                    As[xs.stop, o] = 1.0            # hold state <- this phase's output
            M = np.eye(ns) - Es
            if abs(np.linalg.det(M)) < 1e-12:
                raise ValueError('the loop has an algebraic loop with no solution (I - E_s singular)')
            Sx, Sw = np.linalg.solve(M, Ex), np.linalg.solve(M, Ew)
            A[i], B[i] = Ax + As @ Sx, As @ Sw
            C[i], D[i] = sel @ Sx, sel @ Sw
        return lf.PeriodicSS(A, B, C, D, self.T)


def _discrete(sys: ct.LTI, T: float) -> ct.LTI:
    return ct.sample_system(ct.ss(sys), T, method='zoh') if ct.isctime(sys, strict=True) else sys


def periodic_loop(parts: LoopParts, strategy: str) -> lf.PeriodicSS:
    """The closed loop of ``strategy`` at T with N phases, inputs (r, d), outputs (y, u).

    fast (Fig. 1): e = r - y, u = G_R e. ic (Fig. 2): the controller sees y at k mod N = 0 and the
    model output (model driven by u, never reset) elsewhere. mbdr (Fig. 3): e = r - y and
    v = G1 e at k mod N = 0, v held for N periods, u = G2 v every period.
    """
    T, N = parts.T, parts.N
    slow = np.arange(N) == 0
    b = LoopBuilder(T, N)
    b.block(_discrete(parts.plant, T), 'u', 'yp')
    b.sum('y', {'yp': 1.0, 'd': 1.0})
    if strategy == 'fast':
        b.sum('e', {'r': 1.0, 'y': -1.0})
        b.block(parts.GR, 'e', 'u')
    elif strategy == 'ic':
        b.block(_discrete(parts.model, T), 'u', 'ym')
        b.switch('yhat', 'y', 'ym', slow)
        b.sum('e', {'r': 1.0, 'yhat': -1.0})
        b.block(parts.GR, 'e', 'u')
    elif strategy == 'mbdr':
        b.sum('e', {'r': 1.0, 'y': -1.0})
        b.block(parts.G1, 'e', 'v', clock=slow)
        b.block(parts.G2, 'v', 'u')
    else:
        raise ValueError(f'unknown strategy {strategy!r} (expected one of {", ".join(ANALYSIS_STRATEGIES)})')
    return b.build()


def closed_loop(parts: LoopParts, strategy: str, inp: str = 'reference', out: str = 'y') -> ct.StateSpace:
    """The lifted closed loop (N x N at T0) from r ('reference') or d ('disturbance') to y or u."""
    inputs = {'reference': 0, 'disturbance': 1}
    if inp not in inputs:
        raise ValueError(f"input must be 'reference' or 'disturbance', got {inp!r}")
    return periodic_loop(parts, strategy).select([inputs[inp]], [OUTPUTS.index(out)]).lift()


def lifted_loop_algebra(parts: LoopParts, strategy: str) -> dict[str, ct.StateSpace]:
    """Y/R and Y/D at T0 by Kranc operators and block algebra (eqs. 9-11, Figs. 6-9).

    fast: ū = K (I + P K)^{-1} (r - d); ic: ū = K (I + K̃ K)^{-1} (r - χ3 d) with K̃ of eq. 11;
    mbdr: ū = K_s (I + P^{N,1} K_s)^{-1} S (r - d) with K_s = G2 H G1 and S the slow sampler.
    Then y = P ū + d. Returns {'reference': Y/R, 'disturbance': Y/D}, each N x N at T0.
    """
    T, N = parts.T, parts.N
    T0 = N * T
    P = lf.kranc_zoh(parts.plant, T, T, T0)
    eye = ct.ss([], [], [], np.eye(N), T0)
    if strategy == 'mbdr':
        hold = lf.kranc_dig(ct.tf(np.ones(N), np.r_[1.0, np.zeros(N - 1)], T), T0, T)   # H^{NT,T}
        K = lf.series(lf.kranc_dig(parts.G1, T0, T0), hold, lf.kranc_dig(parts.G2, T, T, T0))
        U = lf.series(lf.slow_sampler(N, T), lf.feedback(K, lf.kranc_zoh(parts.plant, T, T0)))
        S = eye
    elif strategy in ('fast', 'ic'):
        K = lf.kranc_dig(parts.GR, T, T, T0)
        if strategy == 'fast':
            back, S = P, eye
        else:
            back = lf.ic_switch(P, lf.kranc_zoh(parts.model, T, T, T0))
            S = ct.ss([], [], [], np.diag(np.r_[1.0, np.zeros(N - 1)]), T0)   # χ3: d reaches ŷ at sample 0
        U = lf.feedback(K, back)
    else:
        raise ValueError(f'unknown strategy {strategy!r} (expected one of {", ".join(ANALYSIS_STRATEGIES)})')
    yr = lf.series(U, P)
    return {'reference': yr, 'disturbance': lf.parallel(eye, -1 * lf.series(S, U, P))}
