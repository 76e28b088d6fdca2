"""Where a hosted lockstep run's wall and CPU time go: start-up (processes, imports, node build, discovery,
the settle before t_0), the periods, the ordered stop and the teardown.

Each trial runs the default scenario for ``--duration`` simulated seconds (hosted, as the main job's runs
are), marking the runner's phases: the graph started, the recorder holding period 0, the end detected, the
ordered stop done, the processes gone. CPU is this process's plus its children's (the graph_host), so
the fixed cost per run and the cost per period come from two durations measured in the same run.

Run: .venv/bin/python benchmarks/bench_run_phases.py [--repeat 3] [--duration 1 100]
"""
from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time
from pathlib import Path

from dr_ugv_bringup.stack import DEFAULT_SCENARIO
from dr_ugv_experiments import graph, runner
from dr_ugv_experiments.scenario import load_scenario

PHASES = ('start', 'period 0 held', 'end seen', 'ordered stop', 'stopped', 'returned')


def cpu() -> float:
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def trial(scn, duration: float) -> tuple[dict[str, float], float, float]:
    """The time (s) of each phase's end from the call, the wall and the CPU of the run."""
    marks: dict[str, float] = {}
    t0 = time.perf_counter()
    real = {name: getattr(runner, name) for name in ('_wait_for_end', '_ordered_stop', '_held_period')}
    real_stop = graph.Graph.stop

    def held(probe, period):
        k = real['_held_period'](probe, period)
        if k >= 0:
            marks.setdefault('period 0 held', time.perf_counter() - t0)
        return k

    def wait(*args):
        marks['start'] = time.perf_counter() - t0
        try:
            return real['_wait_for_end'](*args)
        finally:
            marks['end seen'] = time.perf_counter() - t0

    def ordered(*args):
        try:
            return real['_ordered_stop'](*args)
        finally:
            marks['ordered stop'] = time.perf_counter() - t0

    def stop(self, *args, **kwargs):
        try:
            return real_stop(self, *args, **kwargs)
        finally:
            marks['stopped'] = time.perf_counter() - t0
    runner._wait_for_end, runner._ordered_stop, runner._held_period = wait, ordered, held
    graph.Graph.stop = stop
    c0 = cpu()
    try:
        with tempfile.TemporaryDirectory() as folder:
            runner.run_scenario(scn, Path(folder) / 'bag', duration=duration, hosted=True)
            marks['returned'] = time.perf_counter() - t0
    finally:
        runner._wait_for_end, runner._ordered_stop, runner._held_period = real.values()
        graph.Graph.stop = real_stop
    return marks, marks['returned'], cpu() - c0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--duration', type=float, nargs=2, default=(1.0, 100.0), metavar=('SHORT', 'LONG'))
    args = parser.parse_args()
    scn = load_scenario(DEFAULT_SCENARIO)
    cost = {}
    for duration in args.duration:
        runs = [trial(scn, duration) for _ in range(args.repeat)]
        phases = {p: statistics.median(m[p] for m, _, _ in runs) for p in PHASES}
        wall, cpu_s = statistics.median(w for _, w, _ in runs), statistics.median(c for _, _, c in runs)
        cost[duration] = cpu_s
        print(f'{duration:g} s simulated: wall {wall:.2f} s, CPU {cpu_s:.2f} s; phases end at '
              + ', '.join(f'{p} {t:.2f} s' for p, t in phases.items()))
    short, long_ = args.duration
    per_period = (cost[long_] - cost[short]) / ((long_ - short) / scn.T)
    fixed = cost[short] - per_period * short / scn.T
    print(f'CPU per period {1e3 * per_period:.2f} ms; fixed CPU per run {fixed:.2f} s')


if __name__ == '__main__':
    main()
