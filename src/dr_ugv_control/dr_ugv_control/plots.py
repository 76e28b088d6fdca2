"""Figures of the control analysis (matplotlib, Agg backend, PNG files)."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from .simulate import SimResult  # noqa: E402

__all__ = ['plot_time_responses']


def plot_time_responses(results: Sequence[SimResult], path: str | Path, title: str = '') -> Path:
    """Output (with the reference) and command of each simulated strategy, one colour each."""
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
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
