"""The main job's wall time against a baseline checkout, measured back to back on this machine.

Targets: issue 11, `./scripts/main.sh` in at most half the wall time of b918cd6 (the version before the
install work); issue 23, at most 0.8x the wall time of 64d6687. Machines of this kind differ, and one
machine's speed for parallel work moves from hour to hour, so the two are timed in turns, this checkout
first and last: base, this, base, ... Each checkout runs its own `./scripts/main.sh` (its own venv and
workspace; the set-up is run once before the timing, so that only the job is timed). Prints every time,
the median of each and their ratio.

A baseline checkout with its set-up:  git worktree add /tmp/base b918cd6 && /tmp/base/scripts/setup.sh
Run: .venv/bin/python benchmarks/bench_main_job.py --base /tmp/base [--rounds 1]
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent      # this checkout: the benchmark times its own main job


# What this venv's start-up put in the environment (the workspace's .pth, the ROS wheels' bootstrapper): a
# checkout's processes must set their own, or the other checkout's installs and libraries leak into them.
INHERITED = ('AMENT_PREFIX_PATH', 'LD_LIBRARY_PATH', '_ROS_WHEELS_BOOTSTRAP_COMPLETE')


def own_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in INHERITED}


def main_job(checkout: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run(['./scripts/main.sh'], cwd=checkout, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   check=True, env=own_env())
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--base', type=Path, required=True, help='baseline checkout, its set-up done')
    parser.add_argument('--rounds', type=int, default=1, help='base runs; this checkout runs one more')
    args = parser.parse_args()
    for checkout in (HERE, args.base):
        subprocess.run(['./scripts/setup.sh'], cwd=checkout, stdout=subprocess.DEVNULL, check=True,
                       env=own_env())
    times: dict[Path, list[float]] = {HERE: [], args.base: []}
    order = [HERE] + [c for _ in range(args.rounds) for c in (args.base, HERE)]
    for checkout in order:
        times[checkout].append(main_job(checkout))
        print(f'{time.strftime("%H:%M")} {checkout}: {times[checkout][-1]:.1f} s', flush=True)
    this, base = statistics.median(times[HERE]), statistics.median(times[args.base])
    print(f'main job: {this:.1f} s against {base:.1f} s for the baseline: {this / base:.2f}x '
          '(issue 23: <= 0.8 against 64d6687)')


if __name__ == '__main__':
    main()
