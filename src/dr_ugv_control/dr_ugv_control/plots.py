"""Figures of the control analysis (matplotlib, Agg backend, PNG files).

Time responses of the strategies, dual-rate Bode diagrams with the alias components (sec. 4.1)
and Nichols charts with the QFT bounds (sec. 4.2). Computation lives in ``drfreq`` and ``qft``.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from dr_ugv_control.drfreq import DRFreqResp  # noqa: E402
from dr_ugv_control.qft import Spec, bound_phases, forbidden_band, nichols_phase  # noqa: E402
from dr_ugv_control.simulate import SimResult  # noqa: E402

__all__ = ['plot_time_responses', 'plot_dr_bode', 'NicholsCurve', 'NicholsPanel', 'plot_nichols_qft']

COLOURS = {'fast': 'tab:blue', 'ic': 'tab:orange', 'mbdr': 'tab:green'}


def plot_time_responses(results: Sequence[SimResult], path: str | Path, title: str = '',
                        ylim: tuple[float, float] | None = None) -> Path:
    """Output (with the reference) and command of each simulated strategy, one colour each.

    ``ylim`` clips the output axis (an unstable loop would hide the others).
    """
    fig, (ax_y, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), height_ratios=[2, 1])
    ax_y.step(results[0].t, results[0].r, where='post', color='0.5', ls='--', label='reference r')
    for res in results:
        ax_y.step(res.t, res.y, where='post', label=f'y, {res.strategy}')
        ax_u.step(res.t, res.u, where='post', label=res.strategy)
    ax_y.set_ylabel('output y(kT)')
    ax_u.set_ylabel('command u(kT)')
    ax_u.set_xlabel('time (s)')
    for ax in (ax_y, ax_u):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize='small')
    if title:
        ax_y.set_title(title)
    if ylim is not None:
        ax_y.set_ylim(*ylim)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _db(x: np.ndarray) -> np.ndarray:
    with np.errstate(divide='ignore'):
        return 20 * np.log10(np.abs(x))


def plot_dr_bode(responses: dict[str, dict[str, DRFreqResp]], path: str | Path, T: float, N: int,
                 title: str = '') -> Path:
    """DR Bode diagrams of Y/R and Y/D (columns) for each strategy (colour), eq. 5.

    Solid: the component at the input frequency ω; dashed: the largest alias component at
    ω + m 2π/(NT), m = 1..N-1 ([47]). ``responses[strategy]['reference' | 'disturbance']``.
    """
    fig, axes = plt.subplots(2, 2, sharex=True, figsize=(11, 7), height_ratios=[3, 2])
    for col, inp in enumerate(('reference', 'disturbance')):
        ax_m, ax_p = axes[0, col], axes[1, col]
        for strategy, by_input in responses.items():
            fr = by_input[inp]
            colour = COLOURS.get(strategy)
            ax_m.semilogx(fr.omega, _db(fr.fundamental), color=colour, label=strategy)
            if fr.gains.shape[0] > 1 and np.abs(fr.gains[1:]).max() > 1e-9:
                ax_m.semilogx(fr.omega, _db(np.abs(fr.gains[1:]).max(axis=0)), color=colour, ls='--',
                              lw=0.9, label=f'{strategy}, largest alias')
            ax_p.semilogx(fr.omega, np.degrees(np.unwrap(np.angle(fr.fundamental))), color=colour)
        name = 'Y/R' if inp == 'reference' else 'Y/D'
        ax_m.set_title(f'{name}: DR frequency response')
        ax_m.set_ylabel('magnitude (dB)')
        ax_p.set_ylabel('phase (deg)')
        ax_p.set_xlabel('ω (rad/s)')
        for ax in (ax_m, ax_p):
            ax.axvline(np.pi / (N * T), color='0.4', ls=':', lw=0.8)
            ax.grid(True, which='both', alpha=0.3)
        ax_m.set_ylim(max(ax_m.get_ylim()[0], -60), ax_m.get_ylim()[1])
        ax_m.legend(fontsize='small', loc='best')
    if title:
        fig.suptitle(f'{title}   (dotted: slow Nyquist π/(NT))')
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


@dataclass(frozen=True)
class NicholsCurve:
    """An open loop L(ω) on a dense grid; ``marks`` are the indices of the QFT frequencies."""

    label: str
    L: np.ndarray
    marks: np.ndarray
    style: str = '-'
    colour: str | None = None


@dataclass(frozen=True)
class NicholsPanel:
    title: str
    curves: list[NicholsCurve]


def plot_nichols_qft(panels: Sequence[NicholsPanel], spec: Spec, omega_qft: np.ndarray,
                     path: str | Path, title: str = '') -> Path:
    """Nichols charts with the QFT bounds |1 + L| = μ (black) and |1 + L| = 1/δ(ω) (one colour per ω).

    L must stay outside every closed bound and above every open one; marks on each open-loop
    curve sit at the QFT frequencies, in the colour of that frequency's bound.
    """
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(omega_qft)))
    fig, axes = plt.subplots(1, len(panels), figsize=(7.5 * len(panels), 6.5), squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        bounds = [(spec.mu, 'k', 1.8, f'|1+L| = μ = {spec.mu:g}')]
        bounds += [(1 / spec.delta(w), c, 1.0, f'|1+L| = 1/δ, ω = {w:.3g}')
                   for w, c in zip(omega_qft, colours, strict=True)]
        for m, colour, lw, label in bounds:
            phase = bound_phases(m)
            lo, hi = forbidden_band(m, phase)
            if m < 1:       # one closed contour: upper edge, then the lower edge back
                keep = np.isfinite(hi)
                phase = np.r_[phase[keep], phase[keep][::-1]]
                hi = np.r_[hi[keep], lo[keep][::-1]]
            ax.plot(phase, hi, color=colour, lw=lw, label=label)
        right = 0.0
        for curve in panel.curves:
            ph = nichols_phase(curve.L)
            right = max(right, min(90.0, float(np.nanmax(ph)) + 5))
            ax.plot(ph, _db(curve.L), curve.style, color=curve.colour, lw=1.4, label=curve.label)
            for j, idx in enumerate(curve.marks):
                ax.plot(ph[idx], _db(curve.L[idx]), 'o', ms=6, mfc=colours[j], mec='k')
        ax.set_xlim(-360, right)
        ax.set_ylim(-40, 50)
        ax.set_xticks(np.arange(-360, 1, 45))
        ax.set_xlabel('open-loop phase (deg)')
        ax.set_ylabel('open-loop magnitude (dB)')
        ax.set_title(panel.title)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize='x-small', loc='upper left')
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
