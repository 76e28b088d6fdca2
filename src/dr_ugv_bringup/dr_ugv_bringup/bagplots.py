"""Figures of analysed runs (matplotlib, Agg): trajectories over the path, wheel speeds, energy."""
from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from .metrics import WHEELS, Run  # noqa: E402

__all__ = ['plot_trajectories', 'plot_wheel_speeds', 'plot_energy', 'plot_runs']


def _label(run: Run) -> str:
    r = run.report
    return f'{Path(r.bag).name} ({r.strategy or "?"}, N={r.N if r.N is not None else "?"})'


def plot_trajectories(runs: Sequence[Run], out: str | os.PathLike[str]) -> Path:
    """Ground-truth x-y trajectories (m) of all runs over the first run's path; saves a PNG."""
    fig, ax = plt.subplots(figsize=(7, 6))
    path_xy = runs[0].series.path_xy
    ax.plot(path_xy[:, 0], path_xy[:, 1], 'k--', lw=2, label='path')
    for run in runs:
        ax.plot(run.series.xy[:, 0], run.series.xy[:, 1], lw=1, label=_label(run))
    ax.set(xlabel='x (m)', ylabel='y (m)', title='Trajectories over the path', aspect='equal')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out)


def plot_wheel_speeds(runs: Sequence[Run], out: str | os.PathLike[str]) -> Path:
    """Per wheel, the true speed and the held reference (rad/s) against time (s); one row per run."""
    fig, axes = plt.subplots(len(runs), 2, figsize=(11, 2.6 * len(runs)), squeeze=False, sharex=True)
    for row, run in zip(axes, runs, strict=True):
        s = run.series
        for ax, w in zip(row, WHEELS, strict=True):
            ax.plot(s.t_wheel, s.speed[w], lw=0.8, label='speed')
            ax.step(s.t_wheel, s.speed_ref[w], where='post', lw=0.8, label='reference')
            ax.set(title=f'{_label(run)}: {w} wheel', ylabel='rad/s')
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7, loc='lower right')
    for ax in axes[-1]:
        ax.set_xlabel('t (s)')
    return _save(fig, out)


def plot_energy(runs: Sequence[Run], out: str | os.PathLike[str]) -> Path:
    """Cumulative motor (solid) and sensor (dashed) energy (J) against time (s) for all runs."""
    fig, (ax_m, ax_s) = plt.subplots(1, 2, figsize=(11, 4))
    for run in runs:
        s = run.series
        line, = ax_m.plot(s.t_motor, s.motor_energy, label=_label(run))
        ax_s.plot(s.t_sensor, s.sensor_energy, '--', color=line.get_color(), label=_label(run))
    ax_m.set(title='Cumulative motor electrical energy', xlabel='t (s)', ylabel='J')
    ax_s.set(title='Cumulative sensor energy', xlabel='t (s)', ylabel='J')
    for ax in (ax_m, ax_s):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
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
