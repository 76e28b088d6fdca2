"""Figures of analysed runs (matplotlib, Agg): trajectories over the path, wheel speeds, energy.

Runs are grouped by case (the bag name without its ``_<strategy>_N<n>`` suffix, as ``scenario compare``
names them): one panel per case, one colour per strategy, one line style per N.
"""
from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from dr_ugv_analysis.run import Run  # noqa: E402

__all__ = ['plot_trajectories', 'plot_wheel_speeds', 'plot_energy', 'plot_runs']

COLOURS = {'fast': 'tab:blue', 'ic': 'tab:orange', 'ic-realign': 'tab:purple', 'mbdr': 'tab:green'}
STYLES = ['-', '--', ':', '-.']


def _case(run: Run) -> str:
    r = run.report
    name = Path(r.bag).name
    return re.sub(rf'_{re.escape(str(r.strategy))}_N{r.N}$', '', name) if r.strategy else name


def _cases(runs: Sequence[Run]) -> dict[str, list[Run]]:
    groups: dict[str, list[Run]] = {}
    for run in runs:
        groups.setdefault(_case(run), []).append(run)
    return groups


def _style(run: Run, Ns: list) -> dict:
    r = run.report
    return {'color': COLOURS.get(r.strategy, 'tab:gray'), 'ls': STYLES[Ns.index(r.N) % len(STYLES)],
            'label': f'{r.strategy}, N = {r.N}'}


def _panels(n: int, width: float, height: float):
    cols = min(n, 3)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, axes.flat


def plot_trajectories(runs: Sequence[Run], out: str | os.PathLike[str]) -> Path:
    """Ground-truth x-y trajectories (m) over the recorded path, one panel per case (Fig. 23)."""
    groups = _cases(runs)
    Ns = sorted({r.report.N for r in runs}, key=str)
    fig, axes = _panels(len(groups), 5.2, 5.0)
    for ax, (case, group) in zip(axes, groups.items(), strict=False):
        path_xy = group[0].series.path_xy
        ax.plot(path_xy[:, 0], path_xy[:, 1], color='k', lw=3, alpha=0.25, label='path')
        for run in group:
            ax.plot(run.series.xy[:, 0], run.series.xy[:, 1], lw=1, **_style(run, Ns))
        ax.set(xlabel='x (m)', ylabel='y (m)', title=f'{case}: trajectories', aspect='equal')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc='best')
    return _save(fig, out)


def plot_wheel_speeds(runs: Sequence[Run], out: str | os.PathLike[str]) -> Path:
    """Left-wheel speed and its held reference (rad/s) against time (s), one panel per case."""
    groups = _cases(runs)
    Ns = sorted({r.report.N for r in runs}, key=str)
    fig, axes = _panels(len(groups), 6.0, 3.6)
    for ax, (case, group) in zip(axes, groups.items(), strict=False):
        for run in group:
            s, style = run.series, _style(run, Ns)
            ax.plot(s.t_wheel, s.speed['left'], lw=0.8, **style)
            ax.step(s.t_wheel, s.speed_ref['left'], where='post', lw=0.6, color=style['color'],
                    ls=style['ls'], alpha=0.4)
        ax.set(title=f'{case}: left wheel (faint: reference)', xlabel='t (s)', ylabel='rad/s')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc='lower right')
    return _save(fig, out)


def plot_energy(runs: Sequence[Run], out: str | os.PathLike[str]) -> Path:
    """Motor and sensor energy (J) of each run as bars (colour: strategy), and the cumulative motor energy."""
    fig, (ax_m, ax_s, ax_c) = plt.subplots(1, 3, figsize=(16, 4.8), width_ratios=[2, 2, 2])
    names = [Path(r.report.bag).name for r in runs]
    x = np.arange(len(runs))
    colours = [COLOURS.get(r.report.strategy, 'tab:gray') for r in runs]
    for ax, key, title in ((ax_m, 'motor_energy_J', 'Motor electrical energy'),
                           (ax_s, 'sensor_energy_J', 'Position-sensor energy')):
        ax.bar(x, [getattr(r.report, key) for r in runs], color=colours)
        ax.set_xticks(x, names, rotation=70, ha='right', fontsize=6)
        ax.set(ylabel='J', title=f'{title} per run (colour: strategy)')
        ax.grid(True, axis='y', alpha=0.3)
    Ns = sorted({r.report.N for r in runs}, key=str)
    for run in runs:
        style = _style(run, Ns)
        style['label'] = f'{_case(run)}: {style["label"]}'
        ax_c.plot(run.series.t_motor, run.series.motor_energy, lw=0.8, **style)
    ax_c.set(title='Cumulative motor electrical energy', xlabel='t (s)', ylabel='J')
    ax_c.grid(True, alpha=0.3)
    ax_c.legend(fontsize=5, ncol=2)
    return _save(fig, out)


def plot_runs(runs: Sequence[Run], out_dir: str | os.PathLike[str]) -> list[Path]:
    """The three figures in ``out_dir``: trajectories.png, wheel_speeds.png, energy.png."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    return [plot_trajectories(runs, d / 'trajectories.png'), plot_wheel_speeds(runs, d / 'wheel_speeds.png'),
            plot_energy(runs, d / 'energy.png')]


def _save(fig: plt.Figure, out: str | os.PathLike[str]) -> Path:
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return Path(out)
