"""Runs per second per core of the study's H-path runs: one after the other (dr_ugv_experiments.offline) and
advanced together (dr_ugv_experiments.batch), on the same points of the default study, in this one process.

Run: .venv/bin/python benchmarks/bench_study.py [--points 60] [--batch 60]
Target (issue 15): the batched runner at >= 10x the single-run one.
"""
from __future__ import annotations

import argparse
import os
import time

from dr_ugv_experiments.batch import run_batch
from dr_ugv_experiments.offline import run_offline
from dr_ugv_experiments.study.spec import load_study
from dr_ugv_experiments.study_commands import DEFAULT_STUDY


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--points', type=int, default=60, help='points of the default study to run')
    parser.add_argument('--batch', type=int, default=60, help='runs advanced together')
    args = parser.parse_args()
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


if __name__ == '__main__':
    main()
