"""``dr-ugv study [STUDY]``: the robustness study (dr_ugv_experiments.study): points on Dask, table, maps,
report."""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from dr_ugv_experiments.scenario_commands import add_jobs

__all__ = ['add_subcommands', 'DEFAULT_STUDY']

DEFAULT_STUDY = 'package://dr_ugv_bringup/studies/paper_claim.yaml'


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'study', help='where does MBDR beat IC? a study over model error, N, losses and disturbance',
        description='Draw the points of the study file (a base scenario and its axes), analyse each wheel '
                    'loop (spectral radius, dual-rate sensitivity peak, QFT margins) and run its H path '
                    'with the batched offline runner, on a Dask cluster (local by default); write '
                    'study.parquet, '
                    'study.csv, the maps (PNG) and report.md. Points already computed (cached by content '
                    'hash under OUT/cache) are not computed again: an interrupted study resumes.')
    p.add_argument('study', metavar='STUDY', nargs='?', default=DEFAULT_STUDY,
                   help=f'study file (YAML; default {DEFAULT_STUDY}, installed)')
    p.add_argument('--out', metavar='DIR', help='output folder (default: studies/<name>)')
    add_jobs(p, 'workers of the local cluster (default: one per CPU)')
    p.add_argument('--scheduler', metavar='ADDRESS', type=scheduler_address,
                   help='a running Dask scheduler (tcp://host:8786) instead of a local cluster; its workers '
                        'need dr-ugv installed')
    p.set_defaults(func=_study)


SCHEDULER = re.compile(r'(tcp|tls|ws|wss|ucx|inproc)://[^\s/]+')


def scheduler_address(text: str) -> str:
    """A Dask scheduler's address as Dask writes one (``tcp://host:8786``)."""
    if not SCHEDULER.fullmatch(text):
        raise argparse.ArgumentTypeError(f'{text!r} is not a Dask scheduler address (tcp://host:port)')
    return text


def _study(args) -> int:
    try:
        return _run_study(args)
    except KeyboardInterrupt:
        print('dr-ugv study: interrupted; every point computed is cached: the same command resumes with the '
              'points it lacks', file=sys.stderr)
        return 130


def _run_study(args) -> int:
    from dr_ugv_experiments.study.engine import run_study
    from dr_ugv_experiments.study.outputs import (
        plot_energy,
        plot_stability,
        plot_unmodelled,
        plot_xte_ratio,
        varies_unmodelled,
        write_report,
        write_table,
    )
    from dr_ugv_experiments.study.spec import load_study
    study = load_study(args.study)
    out = Path(args.out) if args.out else Path('studies') / study.name
    print(f'{study.name}: {len(study.points)} points ({study.source})', file=sys.stderr)
    try:
        rows = run_study(study, out, args.jobs, args.scheduler)
    except (OSError, TimeoutError) as exc:      # the scheduler given did not answer
        print(f'dr-ugv study: --scheduler {args.scheduler}: {exc}', file=sys.stderr)
        return 1
    write_table(rows, out)
    plot_xte_ratio(rows, out / 'xte_ratio.png')
    plot_stability(rows, out / 'stability.png')
    plot_energy(rows, out / 'energy.png')
    maps = 'xte_ratio.png, stability.png, energy.png'
    if varies_unmodelled(rows):
        plot_unmodelled(rows, out / 'unmodelled.png')
        maps += ', unmodelled.png'
    report = write_report(rows, out, study.name)
    print(report.read_text())
    print(f'wrote {out}/: study.parquet, study.csv, {maps}, report.md', file=sys.stderr)
    return 0
