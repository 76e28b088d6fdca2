"""Lockstep speed of the whole graph and the latency from measurement to voltage command.

The five nodes run as separate processes from the colcon install (dr_ugv_experiments.graph), on the H path,
in lockstep on /clock with use_sim_time. A probe in this process records, with its receive time, the
gated wheel-speed samples and both voltage commands (that is all it subscribes to, to load the graph as
little as possible). Reported:

* speed: simulated seconds per wall second over the run, from the commands' stamps and receive times;
* latency: for each position sample k, from the sample's arrival to the arrival of the later of the two
  commands stamped t_k (measurement -> gate -> planner -> controllers -> command), ms;
* period: the wall time of one fast period (1 / rate), ms; CPU of every process, % of one core.

The graph runs as every lockstep graph does (dr_ugv_experiments.graph: SCHED_BATCH, each node pinned to a CPU,
Fast DDS writers without positive ACKs). This process runs under SCHED_BATCH too: under the default policy
the probe, woken ~2.3 times a period, would preempt the graph it measures (-9 % measured).

Run: .venv/bin/python benchmarks/bench_lockstep.py [--strategy mbdr] [--duration 120] [--json]
Target: >= 50x real time on the 2-core CI machine.
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import time

from dr_ugv_bringup.stack import stack
from dr_ugv_experiments.graph import Graph, Probe, batch_scheduling
from dr_ugv_ros.periods import PeriodClock

T = 0.1


def cpu_seconds(pid: int) -> float:
    fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def run(strategy: str, duration: float) -> dict:
    clock = PeriodClock(T)
    topics = ['/sensor/wheel_speeds', '/left/voltage_cmd', '/right/voltage_cmd']
    K = round(duration / T)
    graph = Graph(stack(strategy, overrides={'diff_drive_sim': {'duration': duration}}))
    gc.freeze()      # no collector pauses in the probe's receive times (it keeps every message)
    gc.disable()
    with Probe(topics, announce=False) as probe, graph:
        graph.start(probe)
        probe.wait_for(lambda: len(probe.messages['/left/voltage_cmd']) > 0, 60, graph, 'the first period')
        cpu0 = {name: cpu_seconds(graph.pid(name)) for name in graph.names}
        wall0 = time.perf_counter()
        probe.wait_for(lambda: len(probe.messages['/right/voltage_cmd']) >= K and
                       len(probe.messages['/left/voltage_cmd']) >= K, duration * 2 + 60, graph, 'the run')
        wall = time.perf_counter() - wall0
        cpu = {name: (cpu_seconds(graph.pid(name)) - cpu0[name]) / wall * 100 for name in graph.names}
        results = graph.stop()
        with probe.lock:
            rec = {t: {clock.index(m.header.stamp): ns for ns, m in probe.messages[t]} for t in topics}
    gc.enable()
    failed = {n: (r.returncode, r.stderr[-8000:]) for n, r in results.items() if r.returncode != 0}
    if failed:
        raise SystemExit(f'nodes did not exit cleanly (exit code, end of stderr): {failed}')
    left, right = rec['/left/voltage_cmd'], rec['/right/voltage_cmd']
    done = {k: max(left[k], right[k]) for k in left.keys() & right.keys()}
    k0, k1 = min(done), max(done)
    speed = (k1 - k0) * T / ((done[k1] - done[k0]) * 1e-9)
    latency = [(done[k] - ns) * 1e-6 for k, ns in rec['/sensor/wheel_speeds'].items() if k in done]
    return {
        'strategy': strategy, 'periods': k1 - k0 + 1, 'simulated_s': (k1 - k0) * T,
        'speed_x_real_time': speed, 'period_ms': T / speed * 1e3,
        'latency_ms': {'mean': statistics.fmean(latency), 'p50': percentile(latency, 0.5),
                       'p95': percentile(latency, 0.95), 'max': max(latency)},
        'cpu_percent': cpu, 'cores': os.cpu_count(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--strategy', default='mbdr', choices=('fast', 'ic', 'mbdr'))
    parser.add_argument('--duration', type=float, default=120.0, help='simulated seconds (default 120)')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')
    args = parser.parse_args()
    batch_scheduling()
    r = run(args.strategy, args.duration)
    if args.json:
        print(json.dumps(r, indent=2))
        return
    lat = r['latency_ms']
    print(f"lockstep, {r['strategy']}, {r['periods']} periods ({r['simulated_s']:.0f} s simulated), "
          f"5 node processes on {r['cores']} cores")
    print(f"  speed    {r['speed_x_real_time']:7.1f} x real time   (one fast period: "
          f"{r['period_ms']:.2f} ms wall; target >= 50x)")
    print(f"  latency  measurement -> both voltage commands: mean {lat['mean']:.2f} ms, "
          f"p50 {lat['p50']:.2f}, p95 {lat['p95']:.2f}, max {lat['max']:.2f} ms")
    print('  cpu      ' + ', '.join(f'{name} {pct:.0f}%' for name, pct in r['cpu_percent'].items()))


if __name__ == '__main__':
    main()
