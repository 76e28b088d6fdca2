"""Dual-rate frequency response from a lifted model (paper sec. 4.1, eq. 5; Salt & Sala 2014, [47]).

For the input u(pTu) = e^{jω p Tu} the steady-state output of a dual-rate system is a sum of
sinusoids at ω + m·2π/T0, m = 0..Ny-1 (aliases on the output grid Ty = T0/Ny). With the lifted
model G̃ (Ny x Nu at T0) the output over one metaperiod is Y_q = [G̃(e^{jωT0}) v(ω)]_q with
v(ω) = [1, e^{jωTu}, ..., e^{jω(Nu-1)Tu}]^T, and the complex gain of component m is

    c_m(ω) = (1/Ny) Σ_q Y_q e^{-jω q Ty} e^{-j2π m q/Ny},

so c_0 = (1/Ny) [1 e^{-jωTy} ...] G̃ [1 e^{jωTu} ...]^T is eq. 5. For the closed loops of
``loops`` Tu = Ty = T and Nu = Ny = N.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from dr_ugv_control.lifting import PeriodicSS, spectral_radius
from dr_ugv_control.loops import LoopParts, closed_loop

__all__ = ['DRFreqResp', 'dr_freqresp', 'dr_freqresp_bruteforce', 'loop_freqresp', 'exact_grid']


@dataclass(frozen=True)
class DRFreqResp:
    """gains[m, f]: complex gain of the output component at omega[f] + m·2π/T0 (m = 0: the input's)."""

    omega: np.ndarray
    gains: np.ndarray
    T0: float

    @property
    def fundamental(self) -> np.ndarray:
        """The gain at the input frequency (eq. 5)."""
        return self.gains[0]

    @property
    def alias_omega(self) -> np.ndarray:
        """Frequencies (rad/s) of the components, shape like ``gains``."""
        m = np.arange(self.gains.shape[0])[:, None]
        return self.omega[None, :] + m * 2 * np.pi / self.T0


def dr_freqresp(lifted: ct.StateSpace, omega: np.ndarray) -> DRFreqResp:
    """All output components of the dual-rate system with lifted model ``lifted`` (Ny x Nu at T0 = dt).

    Vectorised over ``omega`` (rad/s): one batched solve of (zI - A) X = B v(ω), z = e^{jωT0}.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    T0 = float(lifted.dt)
    Ny, Nu = lifted.noutputs, lifted.ninputs
    A, B, C, D = (np.asarray(m, dtype=float) for m in (lifted.A, lifted.B, lifted.C, lifted.D))
    v = np.exp(1j * np.outer(np.arange(Nu) * T0 / Nu, omega))             # (Nu, F)
    Y = D @ v
    if A.size:
        z = np.exp(1j * omega * T0)
        M = z[:, None, None] * np.eye(A.shape[0]) - A                       # (F, n, n)
        X = np.linalg.solve(M, (B @ v).T[:, :, None])[:, :, 0]              # (F, n)
        Y = Y + C @ X.T
    Yt = Y * np.exp(-1j * np.outer(np.arange(Ny) * T0 / Ny, omega))
    return DRFreqResp(omega, np.fft.fft(Yt, axis=0) / Ny, T0)


def exact_grid(T: float, N: int, window: int, count: int) -> np.ndarray:
    """ω_p = 2π p / (window·N·T), p = 1..count: frequencies at which a window of ``window``
    metaperiods holds whole periods of every component, so that the projection is exact."""
    return 2 * np.pi * np.arange(1, count + 1) / (window * N * T)


def dr_freqresp_bruteforce(psys: PeriodicSS, omega: np.ndarray, window: int = 8,
                           tol: float = 1e-13) -> DRFreqResp:
    """The same components by simulation: drive the SISO periodic system with e^{jωkT} until the
    transient has decayed below ``tol`` (from its spectral radius), then project the output over
    ``window`` metaperiods on each e^{j(ω + m 2π/T0) kT}. Exact on :func:`exact_grid`."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    N, T = psys.N, psys.T
    rho = spectral_radius(psys)
    if rho >= 1:
        raise ValueError(f'the loop is unstable (spectral radius {rho:.6g}): no steady state')
    settle = N * (math.ceil(math.log(tol) / math.log(rho)) if rho > 0 else 1)
    W = window * N
    k = np.arange(settle + W)
    w = np.exp(1j * np.outer(k, omega) * T)[:, None, :]                    # (K, 1, F)
    y = psys.simulate(w)[settle:, 0, :]                                     # (W, F)
    kw = k[settle:]
    m = np.arange(N)
    basis = np.exp(-1j * (omega[None, None, :] + m[:, None, None] * 2 * np.pi / (N * T))
                   * kw[None, :, None] * T)                                  # (N, W, F)
    return DRFreqResp(omega, np.einsum('mwf,wf->mf', basis, y) / W, N * T)


def loop_freqresp(parts: LoopParts, strategy: str, inp: str, omega: np.ndarray) -> DRFreqResp:
    """Components of y for r(kT) = e^{jωkT} ('reference') or d(kT) = e^{jωkT} ('disturbance')."""
    return dr_freqresp(closed_loop(parts, strategy, inp), omega)
