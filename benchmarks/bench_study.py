"""Runs per second per core of the study's H-path runs: one after the other (dr_ugv_experiments.offline) and
advanced together (dr_ugv_experiments.batch), on the same points of the default study, in this one process.

Run: .venv/bin/python benchmarks/bench_study.py [--points 60] [--batch 60]
Target (issue 15): the batched runner at >= 10x the single-run one.

With ``--study POINTS``: a whole study instead (``run_study``: the scenarios, the cache keys, the local
Dask cluster, the chunks, the cache), the default study drawn to about POINTS points (a draw is three:
IC, MBDR and the fast yardstick), into a fresh folder; prints its wall time and the time a point.
Target (issue 27): 10 000 points in <= 10 minutes on a 2-core machine.
"""
from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

from dr_ugv_base.yamlio import read_named
from dr_ugv_experiments.batch import run_batch
from dr_ugv_experiments.offline import run_offline
from dr_ugv_experiments.study.engine import run_study
from dr_ugv_experiments.study.spec import StudyError, load_study, parse_study
from dr_ugv_experiments.study_commands import DEFAULT_STUDY


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--points', type=int, default=60, help='points of the default study to run')
    parser.add_argument('--batch', type=int, default=60, help='runs advanced together')
    parser.add_argument('--study', type=int, metavar='POINTS',
                        help='time a whole study of about POINTS points')
    args = parser.parse_args()
    if args.study:
        return whole_study(args.study)
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})      # one core
    study = load_study(DEFAULT_STUDY)
    scenarios = [study.scenario(p) for p in study.points if not p.question][:args.points]
    start = time.perf_counter()
    single = [run_offline(s) for s in scenarios]
    t_single = time.perf_counter() - start
    start = time.perf_counter()
    batched = [r for i in range(0, len(scenarios), args.batch)
               for r in run_batch(scenarios[i:i + args.batch])]
    t_batch = time.perf_counter() - start
    periods = sum(len(r.t) for r in single)
    assert [len(r.t) for r in batched] == [len(r.t) for r in single]
    print(f'{len(scenarios)} H-path runs of {study.name} ({periods} periods), one core')
    for label, wall in (('one after the other', t_single), (f'batched by {args.batch}', t_batch)):
        rate = len(scenarios) / wall
        print(f'  {label:<20} {rate:8.2f} runs/s  ({1e3 / rate:.0f} ms a run)')
    print(f'  batched / single: {t_single / t_batch:.1f}x')


def whole_study(points: int) -> None:
    data, path = read_named(DEFAULT_STUDY, StudyError, 'study')
    start = time.perf_counter()
    study = parse_study({**data, 'samples': math.ceil(points / 3)}, str(path), path.parent)
    with tempfile.TemporaryDirectory() as out:
        rows = run_study(study, Path(out))
    wall = time.perf_counter() - start
    each = wall / len(rows)
    print(f'{len(rows)} points of {study.name} (with its questions), {os.cpu_count()} cores: {wall:.0f} s, '
          f'{each * 1e3:.1f} ms a point; 10 000 points at this rate: {each * 1e4 / 60:.1f} min')


if __name__ == '__main__':
    main()
