"""Soak: the main job (`dr-ugv scenario compare` on the default scenario) again and again, with two busy
loops beside it, then two main jobs side by side; failures, retried starts and wall times of each.

Each job writes into a fresh folder under --out. A job fails when it exits nonzero; a run that failed is
reported by the compare itself (``<name>: failed: ...``), a start tried twice by ``started again``.

Run: .venv/bin/python benchmarks/bench_main_soak.py [--jobs-in-a-row 10] [--pairs 1] [--out DIR] [--json]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

DR_UGV = Path(sys.executable).with_name('dr-ugv')
BUSY = [sys.executable, '-c', 'while True: pass']


def start(out: Path) -> subprocess.Popen:
    return subprocess.Popen([str(DR_UGV), 'scenario', 'compare', '--out', str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def outcome(proc: subprocess.Popen, began: float) -> dict:
    _, err = proc.communicate()
    lines = err.splitlines()
    return {'exit': proc.returncode, 'wall_s': round(time.monotonic() - began, 1),
            'failed_runs': [ln for ln in lines if ': failed: ' in ln],
            'retried_runs': [ln for ln in lines if 'started again on a fresh domain' in ln],
            'kept_runs': sum(': kept (' in ln for ln in lines)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--jobs-in-a-row', type=int, default=10, help='main jobs one after the other, busy')
    parser.add_argument('--pairs', type=int, default=1, help='pairs of main jobs side by side (quiet)')
    parser.add_argument('--out', type=Path, default=Path('/tmp/dr-ugv-soak'))
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    results = {'in_a_row_busy': [], 'side_by_side': []}
    busy = [subprocess.Popen(BUSY) for _ in range(2)]
    try:
        for i in range(args.jobs_in_a_row):
            began = time.monotonic()
            results['in_a_row_busy'].append(outcome(start(args.out / f'row_{i}'), began))
            print(f'in a row {i + 1}/{args.jobs_in_a_row}: {results["in_a_row_busy"][-1]}', file=sys.stderr)
    finally:
        for proc in busy:
            proc.kill()
    for i in range(args.pairs):
        began = time.monotonic()
        pair = [start(args.out / f'pair_{i}_{j}') for j in (0, 1)]
        results['side_by_side'].append([outcome(p, began) for p in pair])
        print(f'pair {i + 1}/{args.pairs}: {results["side_by_side"][-1]}', file=sys.stderr)
    jobs = results['in_a_row_busy'] + [r for pair in results['side_by_side'] for r in pair]
    summary = {'main_jobs': len(jobs), 'failed_jobs': sum(r['exit'] != 0 for r in jobs),
               'failed_runs': sum(len(r['failed_runs']) for r in jobs),
               'retried_runs': sum(len(r['retried_runs']) for r in jobs),
               'wall_s': [r['wall_s'] for r in jobs]}
    print(json.dumps({**results, 'summary': summary}, indent=1) if args.json else json.dumps(summary))
    return 0 if summary['failed_jobs'] == 0 else 1


if __name__ == '__main__':
    raise SystemExit(main())
