"""QFT analysis of the fast, IC and MBDR loops (paper sec. 4.2; Horowitz; Yaniv & Chait [48]).

Specifications (both are sensitivity bounds, QFT Toolbox ptype 2 / openQsyn ``odsrs``):

* robust stability margins |1 + L(e^{jωT})| ≥ μ for ω in (0, π/T]. This guarantees the gain
  margin GM = 1/(1 - μ) and the phase margin PM = 2·asin(μ/2) (= 180° - 2·acos(μ/2)). The paper
  prints PM = 180° + 2·acos(μ/2), which is the wrong sign of the same expression; we use
  2·asin(μ/2) (μ = 0.3: GM = 1.43 = 3.1 dB, PM = 17.2°).
* output disturbance rejection |1 + L| ≥ 1/δ(ω), i.e. |y/d| ≤ δ(ω), with δ(ω) = ω/w0.

**L of a dual-rate loop.** A DR loop has no SISO open loop at T, so L is defined from the lifted
closed loop: S(ω) is the gain of the DR frequency response of Y/D at the input frequency
(eq. 5 applied to the lifted Y/D), and L(ω) = 1/S(ω) - 1. Then |1 + L| = 1/|S| exactly, both
specifications on L are the specifications on the DR sensitivity, and for the fast loop L equals
G_R^T G_p^T. The alias components of Y/D are not in L; their gains are in ``drfreq``.
A gain k on the controller (G_R for fast and IC, G1 for MBDR) does not move a DR L by k in the
Nichols plane, so :func:`gain_scan` recomputes the lifted loop for each k.

The bounds: with a one-point template (sec. 4.2) the bound on L at ω is the curve |1 + L| = m,
m = μ or 1/δ(ω); in the Nichols plane, at phase φ, the forbidden magnitudes g solve
g² + 2g·cos φ + 1 - m² < 0 (the quadratic inequality of the QFT bound algorithm).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dr_ugv_control.drfreq import dr_freqresp
from dr_ugv_control.lifting import spectral_radius
from dr_ugv_control.loops import loop_parts, periodic_loop

__all__ = ['Margins', 'margins_from_mu', 'forbidden_band', 'equivalent_open_loop', 'Spec',
           'StrategyQFT', 'open_loop', 'analyze_strategy', 'GainScan', 'gain_scan',
           'nichols_phase', 'bound_phases']


@dataclass(frozen=True)
class Margins:
    """Margins guaranteed by |1 + L| ≥ μ: gain margin (ratio and dB), phase margin (deg)."""

    mu: float
    gm: float
    gm_db: float
    pm_deg: float
    pm_paper_deg: float    # the paper's printed 180° + 2 acos(μ/2), for comparison


def margins_from_mu(mu: float) -> Margins:
    """GM = 1/(1 - μ), PM = 2 asin(μ/2) for 0 < μ < 1."""
    if not 0 < mu < 1:
        raise ValueError(f'mu must be in (0, 1), got {mu}')
    gm = 1 / (1 - mu)
    return Margins(mu, gm, 20 * np.log10(gm), float(np.degrees(2 * np.arcsin(mu / 2))),
                   float(180 + np.degrees(2 * np.arccos(mu / 2))))


def forbidden_band(m: float, phase_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) |L| in dB of the region |1 + L| < m at each Nichols phase (deg).

    NaN where no magnitude is forbidden; lower = -inf when the region reaches L = 0 (m > 1).
    For m < 1 the region is the closed contour between the phases ±acos(-sqrt(1 - m²)) mod 360°.
    """
    c = np.cos(np.radians(np.asarray(phase_deg, dtype=float)))
    disc = c ** 2 - (1 - m ** 2)
    root = np.sqrt(np.clip(disc, 0, None))
    g_hi, g_lo = -c + root, -c - root
    exists = (disc >= -1e-12) & (g_hi > 0)
    with np.errstate(divide='ignore'):
        hi = np.where(exists, 20 * np.log10(np.where(exists, g_hi, 1)), np.nan)
        lo = np.where(exists, np.where(g_lo > 0, 20 * np.log10(np.where(g_lo > 0, g_lo, 1)), -np.inf),
                      np.nan)
    return lo, hi


def bound_phases(m: float, step_deg: float = 0.5) -> np.ndarray:
    """A Nichols phase grid on [-360, 0] (deg) that contains the end phases of the bound |1 + L| = m."""
    grid = np.arange(-360, 0 + step_deg / 2, step_deg)
    if m < 1:
        edge = np.degrees(np.arccos(-np.sqrt(1 - m ** 2)))
        grid = np.union1d(grid, [-edge, edge - 360])
    return grid


def equivalent_open_loop(S: np.ndarray) -> np.ndarray:
    """L = 1/S - 1 from the DR sensitivity S (the Y/D gain at the input frequency)."""
    return 1 / np.asarray(S) - 1


def nichols_phase(L: np.ndarray) -> np.ndarray:
    """Unwrapped phase of L (deg) along the array, shifted by 360° so its first value is in (-360, 0]."""
    ph = np.degrees(np.unwrap(np.angle(L)))
    return ph - 360 * np.ceil(ph[0] / 360) if ph.size else ph


@dataclass(frozen=True)
class Spec:
    """|1 + L| ≥ mu on (0, π/T] and |1 + L| ≥ 1/δ(ω), δ(ω) = ω/delta_w0, at the QFT frequencies."""

    mu: float
    delta_w0: float

    def delta(self, omega: np.ndarray) -> np.ndarray:
        return np.asarray(omega, dtype=float) / self.delta_w0


@dataclass(frozen=True)
class StrategyQFT:
    """QFT analysis of one strategy at the frequencies ``omega`` (rad/s)."""

    strategy: str
    omega: np.ndarray
    L_nominal: np.ndarray
    L_real: np.ndarray
    rho_nominal: float
    rho_real: float
    margin_ok: np.ndarray        # |1 + L_real| ≥ μ at each ω
    disturbance_ok: np.ndarray   # |1 + L_real| ≥ 1/δ(ω) at each ω


def _sensitivity(design, strategy: str, plant: str, gain: float,
                 omega: np.ndarray) -> tuple[np.ndarray, float]:
    ps = periodic_loop(loop_parts(design, plant, gain), strategy)
    S = dr_freqresp(ps.select([1], [0]).lift(), omega).fundamental
    return S, spectral_radius(ps)


def open_loop(design, strategy: str, plant: str, omega: np.ndarray, gain: float = 1.0) -> np.ndarray:
    """The DR equivalent open loop L(ω) = 1/S(ω) - 1 of ``strategy`` with the 'real' or 'model' plant."""
    return equivalent_open_loop(_sensitivity(design, strategy, plant, gain, np.asarray(omega, float))[0])


def analyze_strategy(design, strategy: str, spec: Spec, omega: np.ndarray, gain: float = 1.0) -> StrategyQFT:
    """Open loops (nominal: plant = model; real: the loop file's plant) and the specs met."""
    omega = np.asarray(omega, dtype=float)
    S_nom, rho_nom = _sensitivity(design, strategy, 'model', gain, omega)
    S_real, rho_real = _sensitivity(design, strategy, 'real', gain, omega)
    return StrategyQFT(strategy, omega, equivalent_open_loop(S_nom), equivalent_open_loop(S_real),
                       rho_nom, rho_real, 1 / np.abs(S_real) >= spec.mu,
                       1 / np.abs(S_real) >= 1 / spec.delta(omega))


@dataclass(frozen=True)
class GainScan:
    """For each controller gain k: spectral radius of the real loop and the specs met."""

    strategy: str
    gains: np.ndarray
    rho: np.ndarray
    margin_ok: np.ndarray        # |1 + L| ≥ μ on the dense grid
    disturbance_ok: np.ndarray   # |1 + L| ≥ 1/δ at every QFT frequency

    @property
    def feasible(self) -> np.ndarray:
        return (self.rho < 1) & self.margin_ok & self.disturbance_ok

    def ranges(self) -> list[tuple[float, float]]:
        """Contiguous runs of feasible gains, as (first, last) gains of the scan."""
        out, start = [], None
        for k, ok in zip(self.gains, self.feasible, strict=True):
            if ok and start is None:
                start = k
            if ok:
                last = k
            elif start is not None:
                out.append((float(start), float(last)))
                start = None
        if start is not None:
            out.append((float(start), float(last)))
        return out


def gain_scan(design, strategy: str, spec: Spec, omega: np.ndarray, gains: np.ndarray,
              dense: int = 400) -> GainScan:
    """Scan the controller gain k with the real plant: stable (ρ < 1), the margin spec on a grid of
    ``dense`` frequencies in (0, π/T] and the disturbance spec at the QFT frequencies ``omega``."""
    omega = np.asarray(omega, dtype=float)
    grid = np.linspace(np.pi / design.T / dense, np.pi / design.T, dense)
    allw = np.concatenate([omega, grid])
    rho, margin, dist = [], [], []
    for k in gains:
        S, r = _sensitivity(design, strategy, 'real', float(k), allw)
        rho.append(r)
        margin.append(bool(np.all(1 / np.abs(S) >= spec.mu)))
        dist.append(bool(np.all(np.abs(S[:omega.size]) <= spec.delta(omega))))
    return GainScan(strategy, np.asarray(gains, float), np.array(rho), np.array(margin), np.array(dist))
