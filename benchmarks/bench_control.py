"""Cost of one controller update (µs) and offline simulator speed (simulated s per wall s), UGV loop.

Run: .venv/bin/python benchmarks/bench_control.py
"""
from __future__ import annotations

import time
from pathlib import Path

from dr_ugv_control.loopfile import load_loop
from dr_ugv_control.simulate import simulate
from dr_ugv_control.strategies import STRATEGIES, make_strategy
from dr_ugv_control.synthesis import design

LOOP = Path(__file__).resolve().parents[1] / 'src' / 'dr_ugv_control' / 'loops' / 'ugv.yaml'


def best_of(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    spec = load_loop(LOOP)
    des = design(spec)
    updates, steps = 20000, 20000
    print(f'UGV loop {LOOP.name}: T = {spec.T} s, N = {spec.N}')
    print(f'{"strategy":<12}{"update (µs)":>14}{"simulator (sim s / wall s)":>30}')
    for name in STRATEGIES:
        strategy = make_strategy(name, des.controllers)

        def run_updates(strategy=strategy):
            for k in range(updates):
                strategy.update(1.0, 0.5 if k % spec.N == 0 else None)

        per_update = best_of(run_updates) / updates * 1e6
        wall = best_of(lambda name=name: simulate(des, name, steps), repeats=3)
        print(f'{name:<12}{per_update:>14.2f}{steps * spec.T / wall:>30.0f}')


if __name__ == '__main__':
    main()
