"""Speed of the dual-rate frequency response of a lifted closed loop (issue 3; not a timed test).

1000 frequencies in (0, π/T] (the exact grid of a window of ceil(2000/N) metaperiods) for the UGV
loop with the mismatched model, IC and MBDR, N = 3 and N = 10; the same components by brute-force
simulation (``dr_freqresp_bruteforce``) in the same run, their ratio and largest difference.

Run: ``.venv/bin/python benchmarks/bench_drfreq.py``.
"""
import math
import time

import numpy as np

from dr_ugv_control.drfreq import dr_freqresp, dr_freqresp_bruteforce, exact_grid
from dr_ugv_control.loopfile import parse_loop
from dr_ugv_control.loops import loop_parts, periodic_loop
from dr_ugv_control.synthesis import design

UGV = {'T': 0.1, 'plant': {'num': [0.1276], 'den': [0.1235, 1]}, 'model': {'num': [0.2], 'den': [0.2, 1]},
       'controller': {'kind': 'pid', 'Kp': 6, 'Ti': 0.12, 'Td': 0}}


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    for N, limit in ((3, 20e-3), (10, 100e-3)):
        d = design(parse_loop({**UGV, 'N': N}))
        window = math.ceil(2000 / N)
        omega = exact_grid(d.T, N, window, 1000)
        for strategy in ('ic', 'mbdr'):
            ps = periodic_loop(loop_parts(d), strategy).select([0], [0])
            t_lift = best_of(lambda ps=ps, w=omega: dr_freqresp(ps.lift(), w), 20)
            t_brute = best_of(lambda ps=ps, w=omega, W=window: dr_freqresp_bruteforce(ps, w, W), 2)
            err = np.abs(dr_freqresp(ps.lift(), omega).gains
                         - dr_freqresp_bruteforce(ps, omega, window).gains).max()
            verdict = 'ok' if t_lift < limit else 'SLOW'
            print(f'N = {N:2d} {strategy:4s}: lifted (lift + eq. 5, {ps.A.shape[1]} states) '
                  f'{t_lift * 1e3:6.2f} ms (limit {limit * 1e3:.0f} ms, {verdict}); '
                  f'brute force {t_brute * 1e3:7.1f} ms; ratio {t_brute / t_lift:6.0f}x; '
                  f'max |difference| {err:.1e}')


if __name__ == '__main__':
    main()
