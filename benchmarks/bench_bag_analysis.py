"""Bag analysis throughput against a plain rosbags AnyReader + deserialize loop over the same bag.

Builds a synthetic one-hour run (T = 0.1 s, N = 5, every topic of docs/architecture.md at its real rate) in a
temporary folder, then times ``dr_ugv_analysis.analyze`` and the baseline loop (best of ``--repeat``).
Messages/s counts every message of the bag for both. Run: ``python benchmarks/bench_bag_analysis.py``.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests'))
from runbags import write_run  # noqa: E402

from dr_ugv_analysis import analyze  # noqa: E402


def baseline(bag: Path) -> int:
    """Deserialize every message with rosbags; return the count."""
    n = 0
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            n += 1
    return n


def best_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=3600.0, help='run length, s (default one hour)')
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()
    side = 200.0
    path = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 2 * side], [side, 2 * side]] * 2, float)
    path[6:, 1] += 2 * side
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'hour'
        t = time.perf_counter()
        n = write_run(bag, path, duration_s=args.duration, goal_at_s=None)
        size = sum(f.stat().st_size for f in bag.iterdir()) / 2**20
        print(f'bag: {n} messages, {size:.1f} MiB, written in {time.perf_counter() - t:.1f} s')
        report = analyze(bag).report
        print(f'analysis: xte_rms {report.xte_rms_m:.4f} m, motor {report.motor_energy_J:.0f} J, '
              f'{report.pose_samples} poses')
        t_fast = best_time(lambda: analyze(bag), args.repeat)
        t_base = best_time(lambda: baseline(bag), args.repeat)
    print(f'dr_ugv_analysis.analyze     : {t_fast:7.3f} s  {n / t_fast:12,.0f} msg/s')
    print(f'AnyReader + deserialize (baseline)  : {t_base:7.3f} s  {n / t_base:12,.0f} msg/s')
    print(f'ratio: {t_base / t_fast:.1f}x faster')


if __name__ == '__main__':
    main()
