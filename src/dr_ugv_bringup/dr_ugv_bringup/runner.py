"""Run a scenario through the real node graph: every node and the recorder as separate processes.

The scenario becomes parameter overrides of the installed nodes (``scenario_overrides``); the graph
runs in lockstep on /clock (docs/architecture.md) as fast as the machine allows, or at wall-clock pace
with ``realtime``. The run ends at the goal (``/pursuit/tracking`` says ``goal_reached``), at the
scenario's duration limit, or at an explicit ``duration`` (replays: the simulator then stops by itself
at that period, so the run is as long as the one it repeats). Shutdown is ordered so that the bag holds
every message: the simulator first (the lockstep chain stops), then the other nodes once the recorder
has taken what they published, the recorder last.
"""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from dataclasses import dataclass, fields
from importlib.metadata import version
from pathlib import Path

from rclpy.qos import DurabilityPolicy

from dr_ugv_control.loopfile import PID
from dr_ugv_pursuit.pursuit import PursuitParams

from .graph import ROOT, Graph, NodeSpec, Probe, fresh_domain_id, publisher_count, stack, topic_types
from .scenario import WHEELS, Scenario, ScenarioError

__all__ = ['RunError', 'RunResult', 'run_scenario', 'scenario_overrides', 'recorded_topics']

# Wall seconds without /clock progress before a run is declared stalled.
STALL_TIMEOUT = 30.0
# Wall seconds the other publishers stay up after the simulator stops, for the recorder to catch up.
DRAIN_TIME = 1.0


class RunError(RuntimeError):
    """A run that could not complete; the message names the node and says what it reported."""


@dataclass(frozen=True)
class RunResult:
    bag: Path
    goal_reached: bool
    sim_time: float          # s of simulated time run
    wall_time: float         # s
    periods: int


def message_type_name(cls: type) -> str:
    return f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'


def recorded_topics() -> tuple[list[str], list[str]]:
    """``/name:pkg/msg/Type`` for every topic of the stack that this installation can carry, and the
    names of those whose publishers are transient local."""
    table = sorted(topic_types().items())
    return ([f'{name}:{message_type_name(cls)}' for name, (cls, _) in table],
            [name for name, (_, qos) in table if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL])


def scenario_overrides(scn: Scenario, duration: float | None = None) -> dict[str, dict]:
    """Parameter overrides of each node for the scenario (see ros2_ws/params/*.yaml for the names)."""
    common = {'period': scn.T, 'N': scn.N, 'wheel_radius': scn.geometry.wheel_radius,
              'wheel_separation': scn.geometry.wheel_separation}
    pose = scn.initial_pose
    sim = {**common, 'duration': float(duration if duration is not None else scn.duration_limit),
           'initial_pose.x': pose.x, 'initial_pose.y': pose.y, 'initial_pose.yaw': pose.yaw,
           'disturbance.amplitude': scn.disturbance.amplitude, 'disturbance.omega': scn.disturbance.omega,
           'disturbance.acts_on': scn.disturbance.acts_on}
    for w in WHEELS:
        s = scn.servos[w]
        sim.update({f'{w}.gain': s.gain, f'{w}.tau': s.tau, f'{w}.saturation': s.saturation,
                    f'{w}.dead_zone': s.dead_zone, f'{w}.resistance': s.resistance,
                    f'{w}.back_emf': s.back_emf or 0.0})
    g = scn.sensor
    gate = {**common, 'pattern.kind': g.kind, 'pattern.p_loss': g.p_loss,
            'pattern.burst_stay': g.burst_stay, 'pattern.seed': g.seed,
            'energy.per_sample': g.energy_per_sample, 'energy.idle_power': g.idle_power}
    skip = {'wheel_radius', 'wheel_separation'}
    planner = {**common, 'path_file': str(scn.path_file),
               **{f.name: float(getattr(scn.pursuit, f.name)) for f in fields(PursuitParams)
                  if f.name not in skip}}
    out = {'diff_drive_sim': sim, 'sensor_gate': gate, 'pure_pursuit': planner}
    for w in WHEELS:
        loop = scn.loops[w]
        if not isinstance(loop.controller, PID):
            raise ScenarioError(f'{scn.source}: controller: the wheel controller node takes a PID '
                                '({kind: pid, Kp, Ti, Td})')
        out[f'{w}_wheel_controller'] = {
            **common, 'strategy': scn.strategy,
            'plant.num': _coeffs(loop.plant.num), 'plant.den': _coeffs(loop.plant.den),
            'model.num': _coeffs(loop.model.num), 'model.den': _coeffs(loop.model.den),
            'pid.Kp': loop.controller.Kp, 'pid.Ti': loop.controller.Ti, 'pid.Td': loop.controller.Td,
            'mbdr.variant': loop.mbdr_variant, 'mbdr.resample': loop.mbdr_resample}
    return out


def _coeffs(poly) -> list[float]:
    return [float(c) for c in poly[0][0]]


def custom_data(scn: Scenario) -> list[str]:
    """The bag's custom data: what the analysis and ``scenario replay`` need, and the software version."""
    s = scn.servos['left']
    data = {'strategy': scn.strategy, 'N': scn.N, 'scenario': scn.name,
            'software': f'dr-ugv {version("dr_ugv_bringup")}',
            'dead_zone_V': s.dead_zone, 'saturation_V': s.saturation,
            'sensor_energy_per_sample_J': scn.sensor.energy_per_sample, 'scenario_yaml': scn.to_yaml(),
            'scenario_dir': Path(scn.source).resolve().parent}
    return [f'{k}={v}' for k, v in data.items()]


def run_scenario(scn: Scenario, bag: Path, realtime: bool = False,
                 duration: float | None = None) -> RunResult:
    """Run ``scn`` through the node graph, recording every topic into the bag folder ``bag``."""
    bag = Path(bag).resolve()
    if bag.exists():
        raise RunError(f'{bag}: the bag folder exists already (choose another --out)')
    overrides = scenario_overrides(scn, duration)
    specs = stack(scn.strategy, scn.N, overrides, probe='scenario_runner')
    topics, durable = recorded_topics()
    names = {spec.name for spec in specs}
    expect = [f'{name}={publisher_count(name, names)}' for name in (t.split(':')[0] for t in topics)]
    recorder = NodeSpec('dr_ugv_bringup', 'recorder', 'recorder', [], {
        'output': str(bag), 'topics': topics, 'durable_topics': durable, 'custom_data': custom_data(scn),
        'expect_publishers': expect, 'ready_node': 'recorder_ready'})
    sim = specs[0]
    # The simulator starts period 0 only once the recorder listens to every publisher of the graph.
    sim.overrides['wait_for_nodes'] = [*sim.overrides.get('wait_for_nodes', []), 'recorder_ready']
    sim.overrides['lockstep'] = not realtime
    graph = Graph([recorder, *specs], domain=fresh_domain_id(), use_sim_time=not realtime)
    started = time.monotonic()
    with Probe(['/pursuit/tracking', '/clock'], domain=graph.domain, name='scenario_runner') as probe:
        graph.start()
        try:
            goal, periods = _wait_for_end(graph, probe, scn, duration, realtime)
        except BaseException:
            graph.stop()
            raise
        results = _ordered_stop(graph)
    # The run's work is done once the nodes are told to stop; a node whose DDS teardown then fails (rare,
    # in rcl_node_fini) loses nothing, so it is reported, not fatal. The bag must be closed, though.
    for r in results.values():
        if r.returncode not in (0, -signal.SIGINT):
            log = bag.with_name(f'{bag.name}.{r.name}.log')
            log.write_text(r.stderr)
            print(f'warning: {r.name} ended with {r.returncode} while shutting down (its stderr: {log}): '
                  f'{_last_line(r.stderr)}', file=sys.stderr)
    if not (bag / 'metadata.yaml').is_file():
        raise RunError(f'recorder: the bag {bag} was not closed ({_last_line(results["recorder"].stderr)}); '
                       'try dr-ugv bag salvage')
    return RunResult(bag, goal, periods * scn.T, time.monotonic() - started, periods)


def _wait_for_end(graph: Graph, probe: Probe, scn: Scenario, duration: float | None,
                  realtime: bool) -> tuple[bool, int]:
    limit = duration if duration is not None else scn.duration_limit
    last_k, last_change = -1, time.monotonic()
    while True:
        for name, code in graph.poll().items():
            if code is not None:
                raise RunError(f'{name} exited with {code}: {_last_line(graph.stderr(name))}')
        clocks = probe.get('/clock')
        k = round((clocks[-1].clock.sec * 1e9 + clocks[-1].clock.nanosec) / (scn.T * 1e9)) if clocks else -1
        goal = duration is None and any(_goal(m) for m in probe.get('/pursuit/tracking'))
        if goal or k >= round(limit / scn.T):
            return goal, max(k, 0)
        if k != last_k:
            last_k, last_change = k, time.monotonic()
        elif time.monotonic() - last_change > STALL_TIMEOUT and not realtime:
            raise RunError(f'the lockstep graph stalled at period {k} for {STALL_TIMEOUT:.0f} s')
        time.sleep(0.05)


def _goal(msg) -> bool:
    return any(v.key == 'goal_reached' and v.value == 'true' for v in msg.values)


def _ordered_stop(graph: Graph) -> dict:
    """SIGINT the simulator, let the recorder catch up, then the other nodes, the recorder last."""
    order = [['diff_drive_sim'], [n for n in graph.procs if n not in ('diff_drive_sim', 'recorder')],
             ['recorder']]
    for i, names in enumerate(order):
        for name in names:
            graph.procs[name][0].send_signal(signal.SIGINT)
        for name in names:
            try:
                graph.procs[name][0].wait(timeout=20)
            except subprocess.TimeoutExpired:
                pass
        if i == 0:
            time.sleep(DRAIN_TIME)
    return graph.stop()


def _last_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else '(no message)'


def default_bag(scn: Scenario, name: str) -> Path:
    return ROOT / 'bags' / scn.name / name

