"""Soak: scenario runs back to back with both cores busy; every message published is recorded.

Runs the default scenario (MBDR, N = 3, the paper's mismatch) for ``--duration`` simulated seconds,
``--runs`` times with the recorder in the lockstep loop (the simulator stays within RECORDER_WINDOW periods
of it) and as many times without (recorder_window 0: the graph may outrun the recorder), each with
``--busy`` busy loops beside it. Prints, per mode, the messages published (the nodes' /publish_counts)
and recorded per topic over all runs, each run's verification, and the lockstep speed (median, min–max):
what the guarantee costs.

Run: .venv/bin/python benchmarks/bench_soak.py [--runs 10] [--busy 2] [--duration 60]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from dr_ugv_bag import open_bag, read_raw
from dr_ugv_bag.verify import PUBLISH_COUNTS, needed_topics, publish_reports, published_totals, verify
from dr_ugv_bringup.stack import DEFAULT_SCENARIO
from dr_ugv_experiments.runner import RECORDER_WINDOW, RunError, run_scenario
from dr_ugv_experiments.scenario import load_scenario


def soak(window: int, runs: int, duration: float, folder: Path) -> None:
    scn = load_scenario(DEFAULT_SCENARIO)
    published: dict[str, int] = {}
    recorded: dict[str, int] = {}
    speeds, incomplete = [], 0
    for i in range(runs):
        bag = folder / f'w{window}_{i}'
        try:
            result = run_scenario(scn, bag, duration=duration, recorder_window=window)
        except RunError as exc:
            print(f'  run {i}: {exc}')
            incomplete += 1
            continue
        speeds.append(result.speed)
        b = open_bag(bag)
        raw = read_raw(b, needed_topics(b))
        verdict = verify(b, raw)
        incomplete += not verdict.complete
        for t, n in published_totals(publish_reports(raw[PUBLISH_COUNTS])).items():
            published[t] = published.get(t, 0) + n
        for t, info in b.topics.items():
            recorded[t] = recorded.get(t, 0) + info.message_count
        print(f'  run {i}: {result.speed:.1f}x real time, '
              f"{'complete' if verdict.complete else 'INCOMPLETE: ' + '; '.join(verdict.defects)[:300]}")
    label = f'recorder window {window}' if window else 'no recorder window'
    print(f'{label}: {runs} runs of {duration:.0f} s, {runs - incomplete} complete')
    if speeds:
        print(f'  lockstep speed: median {statistics.median(speeds):.1f}x real time '
              f'(min {min(speeds):.1f}x, max {max(speeds):.1f}x)')
    for t in sorted(published):
        lost = published[t] - recorded.get(t, 0)
        print(f'  {t:28s} published {published[t]:7d}  recorded {recorded.get(t, 0):7d}  lost {lost}')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=10)
    parser.add_argument('--busy', type=int, default=2, help='busy loops beside the runs')
    parser.add_argument('--duration', type=float, default=60.0, help='simulated s per run')
    args = parser.parse_args()
    loops = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(args.busy)]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for window in (RECORDER_WINDOW, 0):
                soak(window, args.runs, args.duration, Path(tmp))
    finally:
        for p in loops:
            p.kill()


if __name__ == '__main__':
    main()
