"""Lockstep speed of a run's graph with a process per node (`--processes`), hosted in one graph_host process
(each node with its own context and command line, all on one executor: what `dr-ugv scenario run` does),
and composed on one context and one executor in one process. Each alone, then two of a kind side by side.

The measurement behind graph_host (the main job runs two graphs at once). The first two are real runs
(`run_scenario`); the composed one is a prototype, not a mode of the stack: no runner, no ordered stop, no
closed bag, its nodes built with rclpy's ``cli_args`` from their command lines (so each gets the parameters
its process would). All have the recorder in the loop with its window. Speed: simulated s per wall s, for a
run between the first and the last /recorder/progress the runner received (RunResult.speed), for the
composed graph between the simulator's first and last period.

Run: .venv/bin/python benchmarks/bench_composed.py [--duration 200] [--strategy ic]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from dr_ugv_base.share import resolve
from dr_ugv_bringup.stack import DEFAULT_SCENARIO, LOCKSTEP_PROFILE
from dr_ugv_experiments.nodes.graph_host import node_class as hosted_class
from dr_ugv_experiments.scenario import load_scenario

KINDS = ('processes', 'hosted', 'composed')


class _Nodes:
    """Several nodes' entities, read by LeanExecutor as one node's."""

    def __init__(self, nodes):
        self.nodes, self.context = nodes, nodes[0].context

    def _all(self, kind: str) -> list:
        return [entity for node in self.nodes for entity in getattr(node, kind)]

    subscriptions = property(lambda self: self._all('subscriptions'))
    timers = property(lambda self: self._all('timers'))
    guards = property(lambda self: self._all('guards'))
    services = property(lambda self: self._all('services'))


def composed(scn, bag: Path, duration: float) -> float:
    """The run's nodes in this process, on one context and one executor."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from dr_ugv_experiments.runner import run_specs
    from dr_ugv_ros.node import LeanExecutor, PublishCounts
    os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(resolve(LOCKSTEP_PROFILE)))
    with tempfile.TemporaryDirectory() as tmp:
        specs = run_specs(scn, bag, duration=duration, controllers_dir=Path(tmp), probe=None)
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        nodes = []
        for spec in specs:
            command = spec.command(use_sim_time=True, overrides_file=spec.write_overrides(tmp))
            nodes.append(hosted_class(spec.package, spec.executable)[0](cli_args=command[1:]))
            if spec.executable != 'recorder':     # the recorder waits for each node's report publisher
                PublishCounts().attach(nodes[-1])
        sim = nodes[1]
        try:
            LeanExecutor(_Nodes(nodes)).spin(until=lambda: len(sim.wall) > 1)    # its first and last period
        except ExternalShutdownException:
            pass
        speed = sim.sim.k * scn.T / (sim.wall[1] - sim.wall[0])
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return speed




def child(kind: str, strategy: str, duration: float, bag: Path) -> None:
    scn = load_scenario(DEFAULT_SCENARIO).with_overrides(strategy=strategy)
    if kind == 'composed':
        speed = composed(scn, bag, duration)
    else:
        from dr_ugv_experiments.runner import run_scenario
        speed = run_scenario(scn, bag, duration=duration, hosted=kind == 'hosted').speed
    print(json.dumps({'speed': speed}))


def run(kinds: list[str], strategy: str, duration: float, out: Path) -> list[float]:
    """One child per kind, all at once, each on a domain block of its own; their speeds."""
    procs = []
    for i, kind in enumerate(kinds):
        domain = str(1 + 10 * ((os.getpid() + 1 + i) % 10))
        env = {**os.environ, 'DR_UGV_DOMAIN_ID': domain, 'ROS_DOMAIN_ID': domain,
               'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
        bag = out / f'{kind}-{len(list(out.iterdir()))}-{i}'
        procs.append(subprocess.Popen([sys.executable, __file__, '--child', kind, '--strategy', strategy,
                                       '--duration', str(duration), '--bag', str(bag)], env=env,
                                      stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True))
    return [json.loads(p.communicate()[0].strip().splitlines()[-1])['speed'] for p in procs]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=200.0, help='simulated s of each run')
    parser.add_argument('--strategy', default='ic')
    parser.add_argument('--child', choices=KINDS, help=argparse.SUPPRESS)
    parser.add_argument('--bag', type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return child(args.child, args.strategy, args.duration, args.bag)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        rows = {}
        for kind in KINDS:
            rows[kind] = (run([kind], args.strategy, args.duration, out)[0],
                          run([kind, kind], args.strategy, args.duration, out))
    print(f'{args.duration:.0f} simulated s of the default scenario, {args.strategy}; speed in simulated s '
          'per wall s')
    for kind, (alone, pair) in rows.items():
        print(f'  {kind:10s} alone {alone:5.1f}x   two side by side {pair[0]:5.1f}x and {pair[1]:5.1f}x '
              f'(together {sum(pair):5.1f}x)')
    p = rows['processes']
    for kind in KINDS[1:]:
        k = rows[kind]
        print(f'{kind} / processes: alone {k[0] / p[0]:.2f}x, two side by side together '
              f'{sum(k[1]) / sum(p[1]):.2f}x')


if __name__ == '__main__':
    main()
