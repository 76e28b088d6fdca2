"""Run a scenario through the real node graph: every node and the recorder as separate processes, or
hosted in one graph_host process (one context and one executor, each node built with its own command line).

The scenario becomes parameter overrides of the installed nodes (``scenario_overrides``); the graph
runs in lockstep on /clock (docs/architecture.md) as fast as the machine allows, or at wall-clock pace
with ``realtime``. The run ends at the goal (``/pursuit/tracking`` says ``goal_reached``), at the
scenario's duration limit, or at an explicit ``duration`` (replays: the simulator then stops by itself
at that period, so the run is as long as the one it repeats). Shutdown is ordered so that the bag holds
every message: the simulator first (the lockstep chain stops), then, once the recorder holds its last
period, the other nodes and the recorder together: the recorder closes the bag only when every node's
reported messages are in.
"""
from __future__ import annotations

import math
import os
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, fields, replace
from importlib.metadata import version
from pathlib import Path

from rclpy.duration import Duration

from dr_ugv_bag.rosio import recorded_topics
from dr_ugv_bag.stamps import STAMP_KEY
from dr_ugv_bringup.stack import NodeSpec, publisher_count, stack
from dr_ugv_control.controllers import save_controllers
from dr_ugv_control.loopfile import PID
from dr_ugv_control.synthesis import design
from dr_ugv_experiments.domains import DomainClaim, claim_domain
from dr_ugv_experiments.fingerprint import run_key
from dr_ugv_experiments.graph import Graph, Probe
from dr_ugv_experiments.scenario import Scenario, ScenarioError
from dr_ugv_pursuit.pursuit import PursuitParams
from dr_ugv_ros.interfaces import PERIOD_TOPICS, PROGRESS, PUBLISH_COUNTS, RUN_OUTCOME, WHEELS, resolved
from dr_ugv_ros.node import EX_TEMPFAIL
from dr_ugv_ros.params import param_name
from dr_ugv_ros.periods import PeriodClock

__all__ = ['RunError', 'RunResult', 'run_scenario', 'run_specs', 'scenario_overrides']

# Wall seconds without recorder progress before a run is declared stalled (real time: beyond its cadence).
STALL_TIMEOUT = 30.0
# The recorder's progress cadence (its `progress_every`): periods.
PROGRESS_EVERY_PERIODS = 10
# The simulator's first message of a period, whose stamp is its first period (transient local: a reader
# matched late gets it too).
FIRST_PERIOD_TOPIC = '/wheel_encoders'
# Lockstep: the simulator never publishes a period more than this many periods ahead of the newest one the
# recorder holds completely (below every writer's history depth, so no sample can be overwritten unread).
RECORDER_WINDOW = 100
# Wall seconds the recorder may take to hold the simulator's last period once it has stopped.
PROGRESS_TIMEOUT = 60.0
# Wall seconds the recorder may take, at its stop, for the nodes' publish counts and their messages.
CLOSE_TIMEOUT = 10.0
# Wall seconds this process's reader may lag behind the recorder in taking the simulator's publish counts.
REPORT_GRACE = 5.0
# Wall seconds between two progress reports of a run.
PROGRESS_EVERY = 0.5


class RunError(RuntimeError):
    """A run that could not complete; the message names the node and says what it reported.
    ``retry``: worth one more try on a fresh domain: the graph never reached period 0 (the recorder held
    none) because it stalled or its graph_host died, not because a node failed on its own; or the simulator
    found another graph on the domain (exit 75)."""

    def __init__(self, message: str, retry: bool = False):
        super().__init__(message)
        self.retry = retry


@dataclass(frozen=True)
class RunResult:
    bag: Path
    goal_reached: bool
    sim_time: float          # s of simulated time run
    wall_time: float         # s, start-up and shutdown included
    periods: int
    outcome: str             # goal | duration_limit
    speed: float             # simulated s per wall s between the first and last /recorder/progress received
    retried: str = ''        # why the first attempt failed, if the run was started again (a stalled start)


def scenario_overrides(scn: Scenario, duration: float | None = None,
                       controllers_dir: Path | None = None) -> dict[str, dict]:
    """Parameter overrides of each node for the scenario (names: dr_ugv_bringup's config/*.yaml).

    With ``controllers_dir``, each wheel's controllers are synthesised here and written there, and the
    wheel controllers are given the file instead of the loop (so they start without python-control)."""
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
                    f'{w}.back_emf': s.back_emf or 0.0, f'{w}.lag': s.lag, f'{w}.delay': s.delay})
    g = scn.sensor
    gate = {**common, 'pattern.kind': g.kind, 'pattern.p_loss': g.p_loss,
            'pattern.burst_stay': g.burst_stay, 'pattern.seed': g.seed,
            'energy.per_sample': g.energy_per_sample, 'energy.idle_power': g.idle_power}
    skip = {'wheel_radius', 'wheel_separation'}
    planner = {**common, 'path_file': str(scn.path_file),
               **{param_name(f): float(getattr(scn.pursuit, f.name)) for f in fields(PursuitParams)
                  if f.name not in skip}}
    odometry = {**common, **{f'initial_pose.{a}': sim[f'initial_pose.{a}'] for a in ('x', 'y', 'yaw')}}
    out = {'diff_drive_sim': sim, 'sensor_gate': gate, 'pure_pursuit': planner, 'wheel_odometry': odometry}
    for w in WHEELS:
        loop = scn.loops[w]
        if not isinstance(loop.controller, PID):
            raise ScenarioError(scn.source, 'controller', 'the wheel controller node takes a PID '
                                '({kind: pid, Kp, Ti, Td, Nd})')
        out[f'{w}_wheel_controller'] = {**common, 'strategy': scn.strategy}
        if controllers_dir is not None:
            path = Path(controllers_dir) / f'{w}_controllers.yaml'
            save_controllers(design(loop).controllers, path)
            out[f'{w}_wheel_controller']['controllers_file'] = str(path)
            continue
        out[f'{w}_wheel_controller'] |= {
            'plant.num': _coeffs(loop.plant.num), 'plant.den': _coeffs(loop.plant.den),
            'plant.dt': float(loop.plant.dt or 0.0),
            'model.num': _coeffs(loop.model.num), 'model.den': _coeffs(loop.model.den),
            'pid.Kp': loop.controller.Kp, 'pid.Ti': loop.controller.Ti, 'pid.Td': loop.controller.Td,
            'pid.Nd': loop.controller.Nd,
            'mbdr.variant': loop.mbdr_variant, 'mbdr.resample': loop.mbdr_resample}
    return out


def _coeffs(poly) -> list[float]:
    return [float(c) for c in poly[0][0]]


def custom_data(scn: Scenario, period_topics: list[str], reporters: list[str]) -> list[str]:
    """The bag's custom data: what the analysis, its verification and ``scenario replay`` need, and the
    software version."""
    s = scn.servos['left']
    data = {'strategy': scn.strategy, 'N': scn.N, 'scenario': scn.name,
            'software': f'dr-ugv {version("dr_ugv_bringup")}',
            'dead_zone_V': s.dead_zone, 'saturation_V': s.saturation,
            'sensor_energy_per_sample_J': scn.sensor.energy_per_sample, 'scenario_yaml': scn.to_yaml(),
            'scenario_dir': Path(scn.source).resolve().parent, 'period_ns': round(scn.T * 1e9),
            'period_topics': ','.join(period_topics), 'publishers': ','.join(reporters),
            'run_key': run_key(scn)}
    return [f'{k}={v}' for k, v in data.items()]


def run_scenario(scn: Scenario, bag: Path, realtime: bool = False, duration: float | None = None,
                 recorder_window: int = RECORDER_WINDOW,
                 progress: Callable[[float], None] | None = None, hosted: bool = False,
                 namespace: str = '') -> RunResult:
    """Run ``scn`` through the node graph, recording every topic into the bag folder ``bag``.

    In lockstep the simulator stays within ``recorder_window`` periods of the recorder (0: not at all,
    which only a benchmark of what the guarantee costs should choose). ``progress(t)`` is told the
    simulated time reached (s) about every :data:`PROGRESS_EVERY` s of wall time. ``hosted``: the nodes in
    one graph_host process (``Graph(hosted=True)``), not a process each. ``namespace``: the whole run,
    recorder and runner included, under it (the bag names its topics so; the analysis reads them alike).

    Raises :class:`RunError` when a node fails; the bag is then closed all the same, holds what was
    published up to the fault and says, on /run_outcome, that the run was aborted and why."""
    bag = Path(bag).resolve()
    if bag.exists():
        raise RunError(f'{bag}: the bag folder exists already (choose another --out)')
    first = ''          # why the first attempt failed, when there is a second
    while True:
        with tempfile.TemporaryDirectory(prefix='dr-ugv-controllers-') as controllers, \
                claim_domain() as domain:
            try:
                return replace(_run(scn, bag, realtime, duration, recorder_window, Path(controllers),
                                    progress or (lambda t: None), hosted, namespace, domain), retried=first)
            except RunError as err:
                if first or not err.retry:
                    raise
                # a graph that never reached period 0: once more, on a fresh domain; the first bag is kept
                first = f'{err} (its files: {set_aside(bag, "first-attempt")}*)'


def set_aside(bag: Path, why: str) -> Path:
    """Move the bag folder and its node logs to ``<bag>.<why>`` and ``<bag>.<why>.<node>.log``, replacing
    what was set aside there before; that name."""
    aside = bag.with_name(f'{bag.name}.{why}')
    for path in [bag, *bag.parent.glob(f'{bag.name}.*.log')]:
        if path.name.startswith(aside.name) or not path.exists():
            continue
        target = aside.with_name(aside.name + path.name[len(bag.name):])
        if target.is_dir():
            shutil.rmtree(target)
        path.replace(target)
    return aside


def run_specs(scn: Scenario, bag: Path, realtime: bool = False, duration: float | None = None,
              recorder_window: int = RECORDER_WINDOW, controllers_dir: Path | None = None,
              probe: str | None = 'scenario_runner', namespace: str = '') -> list[NodeSpec]:
    """The run's nodes, the recorder first: the stack with the scenario's overrides, the recorder of every
    topic into ``bag``, and the simulator waiting for the recorder (and for the node ``probe``) before t_0."""
    overrides = scenario_overrides(scn, duration, controllers_dir)
    specs = stack(scn.strategy, scn.N, overrides, probe=probe, namespace=namespace)
    topics, durable = recorded_topics()
    names = {spec.name for spec in specs}
    recorded = [t.split(':')[0] for t in topics]
    # at wall-clock pace the simulator publishes no /clock: the recorder's progress must not wait for it
    period_topics = [t for t in PERIOD_TOPICS if t in recorded and not (realtime and t == '/clock')]
    expect = [f'{name}={publisher_count(name, names)}' for name in recorded]
    reporters = [resolved(f'/{spec.name}', namespace) for spec in specs]      # fully qualified
    recorder = NodeSpec('dr_ugv_bag', 'recorder', 'recorder', [], {
        'output': str(bag), 'topics': topics, 'durable_topics': durable,
        'custom_data': custom_data(scn, period_topics, reporters), 'expect_publishers': expect,
        'ready_node': 'recorder_ready', 'log_time': 'receive' if realtime else 'stamp', 'period': scn.T,
        'period_topics': period_topics, 'first_period': -1 if realtime else 0, 'expect_reports': reporters,
        'close_timeout': CLOSE_TIMEOUT, 'progress_every': PROGRESS_EVERY_PERIODS}, namespace)
    sim = specs[0]
    # The simulator starts period 0 only once the recorder listens to every publisher of the graph, and in
    # lockstep never runs more than RECORDER_WINDOW periods ahead of what the recorder holds.
    sim.overrides['wait_for_nodes'] = [*sim.overrides.get('wait_for_nodes', []), 'recorder_ready']
    sim.overrides['lockstep'] = not realtime
    sim.overrides['recorder_window'] = 0 if realtime else recorder_window
    if not realtime:    # its domain is claimed for it: any other node there is another graph's
        sim.overrides['only_nodes'] = [*names, recorder.name, recorder.overrides['ready_node'],
                                       *([probe] if probe else [])]
    return [recorder, *specs]


def _run(scn: Scenario, bag: Path, realtime: bool, duration: float | None, recorder_window: int,
         controllers_dir: Path, progress: Callable[[float], None], hosted: bool,
         namespace: str, domain: DomainClaim) -> RunResult:
    specs = run_specs(scn, bag, realtime, duration, recorder_window, controllers_dir, namespace=namespace)
    graph = Graph(specs, domain=domain, use_sim_time=not realtime, hosted=hosted)
    started = time.monotonic()
    # The runner follows the recorder's progress, not /clock: one reader less on the period's busiest topic.
    # In real time it reads the simulator's first period too (FIRST_PERIOD_TOPIC): the duration limit counts
    # from there.
    followed = ['/pursuit/tracking', PROGRESS, PUBLISH_COUNTS] + ([FIRST_PERIOD_TOPIC] if realtime else [])
    with _profile_of(graph), Probe(followed, domain=graph.domain, name='scenario_runner',
                                   namespace=namespace) as probe:
        probe.publisher(RUN_OUTCOME)
        graph.start()
        try:
            outcome = _wait_for_end(graph, probe, scn, duration, realtime, progress)
            outcome = _ordered_stop(graph, probe, outcome, scn.T)
        finally:
            results = graph.stop()
        speed = _speed(probe.messages[PROGRESS], scn.T)
        held = _held_period(probe, scn.T)
    # A node whose DDS teardown fails after its work is done (rare, in rcl_node_fini) lost nothing: warned.
    for r in results.values():
        if r.name != outcome.node and r.returncode not in (0, -signal.SIGINT):
            log = bag.with_name(f'{bag.name}.{r.name}.log')
            log.write_text(r.stderr)
            print(f'warning: {r.name} ended with {r.returncode} while shutting down (its stderr: {log}): '
                  f'{error_line(r.stderr, r.returncode)}', file=sys.stderr)
    if outcome.kind == 'aborted':
        if outcome.node:
            bag.with_name(f'{bag.name}.{outcome.node}.log').write_text(results[outcome.node].stderr)
        kept = 'it holds the run up to the fault, marked aborted' if (bag / 'metadata.yaml').is_file() \
            else 'it was not closed; try dr-ugv bag salvage'
        # a graph that stalled before period 0, or whose graph_host died then, or whose simulator found
        # another graph on its domain (EX_TEMPFAIL, at any time): tried once more; a node that failed on its
        # own (a refused parameter would be refused again; a kill came from outside) is not
        host_died = graph.host is not None and graph.host.proc.returncode not in (0, None)
        raise RunError(f'{outcome.error} (the bag {bag}: {kept})', retry=outcome.code == EX_TEMPFAIL
                       or held < 0 and (not outcome.node or host_died) and outcome.code != 2)
    if not (bag / 'metadata.yaml').is_file():
        raise RunError(f'recorder: the bag {bag} was not closed '
                       f'({error_line(results["recorder"].stderr, results["recorder"].returncode)}); '
                       'try dr-ugv bag salvage')
    periods = outcome.last_period - outcome.first_period
    return RunResult(bag, outcome.kind == 'goal', periods * scn.T, time.monotonic() - started, periods,
                     outcome.kind, speed)


@dataclass
class Outcome:
    """How a run ended: ``goal``, ``duration_limit`` or ``aborted`` (by ``node``, with ``code``)."""

    kind: str
    last_period: int = 0
    node: str = ''
    code: int | None = None
    error: str = ''
    first_period: int = 0       # the simulator's (real time: of the wall clock); not in the message

    def message(self, period: float):
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        level = DiagnosticStatus.ERROR if self.kind == 'aborted' else DiagnosticStatus.OK
        code = '' if self.code is None else str(self.code)
        values = {'outcome': self.kind, 'node': self.node, 'exit_code': code, 'error': self.error,
                  'last_period': str(self.last_period),
                  STAMP_KEY: repr(self.last_period * period)}
        return DiagnosticStatus(level=level, name='scenario_runner', hardware_id='dr_ugv', message=self.kind,
                                values=[KeyValue(key=k, value=v) for k, v in values.items()])


@contextmanager
def _profile_of(graph: Graph):
    """This process's participants made in the block (the probe) get the graph's Fast DDS profile, as its
    nodes do (a lockstep graph's writers: no positive ACKs); the environment is restored after, so a
    later graph or test of this process is not given it unasked."""
    name = 'FASTRTPS_DEFAULT_PROFILES_FILE'
    saved, wanted = os.environ.get(name), graph.env().get(name)
    if wanted is not None:
        os.environ[name] = wanted
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = saved


def _wait_for_end(graph: Graph, probe: Probe, scn: Scenario, duration: float | None,
                  realtime: bool, progress: Callable[[float], None]) -> Outcome:
    limit = round((duration if duration is not None else scn.duration_limit) / scn.T)
    last_k, last_change = -1, time.monotonic()
    told, seen = last_change, 0          # seen: the tracking messages checked (each poll reads the new ones)
    # at wall-clock pace the recorder's progress moves every PROGRESS_EVERY_PERIODS periods of real time
    stall = STALL_TIMEOUT + (PROGRESS_EVERY_PERIODS * scn.T if realtime else 0.0)
    start = None if realtime else 0      # the simulator's first period (in real time: its first stamp)
    while True:
        for name, code in graph.poll().items():
            if code is not None:
                return Outcome('aborted', max(last_k, 0), name, code,
                               f'{name} exited with {code}: {error_line(graph.stderr(name), code)}')
        k = _held_period(probe, scn.T)
        if start is None and (first := probe.since(FIRST_PERIOD_TOPIC, 0)[:1]):
            start = PeriodClock(scn.T).index(first[0].header.stamp)
        tracking = probe.since('/pursuit/tracking', seen)
        seen += len(tracking)
        if duration is None and any(m.goal_reached for m in tracking):
            return Outcome('goal', max(k, 0), first_period=start or 0)
        if start is not None and k - start >= limit:     # the simulator stopped there by itself
            return Outcome('duration_limit', k, first_period=start)
        if k != last_k:
            last_k, last_change = k, time.monotonic()
            if last_change - told >= PROGRESS_EVERY and start is not None:
                told = last_change
                progress((k - start) * scn.T)
        elif time.monotonic() - last_change > stall:
            return Outcome('aborted', max(k, 0), error=f'the {"" if realtime else "lockstep "}graph stalled '
                                                       f'at period {k} for {stall:.0f} s')
        time.sleep(0.05)


def _held_period(probe: Probe, period: float) -> int:
    """The newest period the recorder holds (-1: none yet): the run's progress, stamps only."""
    progress = probe.latest(PROGRESS)
    return PeriodClock(period).index(progress.time_ref) if progress else -1


def _speed(progress: list, period: float) -> float:
    """Simulated s per wall s between the first and the last progress message received."""
    if len(progress) < 2:
        return math.nan
    clock = PeriodClock(period)
    periods = clock.index(progress[-1][1].time_ref) - clock.index(progress[0][1].time_ref)
    return periods * period / max((progress[-1][0] - progress[0][0]) * 1e-9, 1e-9)


def _ordered_stop(graph: Graph, probe: Probe, outcome: Outcome, period: float) -> Outcome:
    """Stop the simulator (the lockstep chain ends), wait until the recorder holds every message of its last
    period, say the outcome on /run_outcome, then stop the other nodes (each reports its publish counts,
    which the recorder checks) and the recorder together. An aborted run is stopped the same way, so that
    what was published before the fault is kept; only the wait for the last period is skipped. Nothing
    waits for a process to exit but the recorder: the simulator's last period is in its publish counts,
    and the recorder itself waits for every node's report and messages before it closes the bag."""
    graph.interrupt(['diff_drive_sim'], timeout=0)
    if outcome.kind != 'aborted':
        try:
            probe.wait_for(lambda: _last_period(probe, period) is not None
                           or not graph.alive('diff_drive_sim'), PROGRESS_TIMEOUT,
                           what="the simulator's publish counts")
            # it exits once the recorder holds its counts; this process's reader may take them a moment
            # later (its executor thread is behind)
            probe.wait_for(lambda: _last_period(probe, period) is not None, REPORT_GRACE,
                           what="the simulator's publish counts")
        except TimeoutError:
            pass            # it said nothing: the run is aborted below
        last = _last_period(probe, period)
        if last is None:
            outcome = replace(outcome, kind='aborted', node='diff_drive_sim',
                              code=graph.poll()['diff_drive_sim'],
                              error='diff_drive_sim stopped without reporting its publish counts')
        else:
            outcome = replace(outcome, last_period=last)
            reached = _wait_for_progress(graph, probe, last, period)
            if reached is not None:
                outcome = replace(outcome, kind='aborted', error=reached)
    pub = probe.publisher(RUN_OUTCOME)
    pub.publish(outcome.message(period))
    pub.wait_for_all_acked(Duration(seconds=5))
    graph.interrupt([n for n in graph.names if n != 'diff_drive_sim'], timeout=CLOSE_TIMEOUT + 10)
    return outcome


def _last_period(probe: Probe, period: float) -> int | None:
    """The simulator's last period: the stamp of its publish counts (it reported them before exiting)."""
    sim = resolved('/diff_drive_sim', probe.namespace)
    reports = [m for m in probe.get(PUBLISH_COUNTS) if m.status and m.status[0].name == sim]
    if not reports:
        return None
    return PeriodClock(period).index(reports[-1].header.stamp)


def _wait_for_progress(graph: Graph, probe: Probe, last: int, period: float) -> str | None:
    """Wait (a handshake, bounded) until /recorder/progress reaches period ``last``; None, or what failed."""
    clock = PeriodClock(period)
    deadline = time.monotonic() + PROGRESS_TIMEOUT
    while True:
        progress = probe.get(PROGRESS)
        if progress and clock.index(progress[-1].time_ref) >= last:
            return None
        if not graph.alive('recorder'):
            return 'the recorder exited before it held the last period'
        if time.monotonic() > deadline:
            held = clock.index(progress[-1].time_ref) if progress else -1
            return (f'the recorder held periods up to {held} only, {PROGRESS_TIMEOUT:.0f} s after the last '
                    f'one ({last})')
        time.sleep(0.02)


def error_line(text: str, code: int | None = None) -> str:
    """What a node said of its failure: its last ERROR or FATAL log line, else the exception line of its
    last traceback, else the signal that ended it, else its last line."""
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    logged = [ln for ln in lines if '[ERROR]' in ln or '[FATAL]' in ln]
    if logged:
        return logged[-1]
    if any(ln.startswith('Traceback') for ln in lines):
        return next(ln for ln in reversed(lines) if not ln.startswith(('File ', '^', '~')))
    if code is not None and code < 0:
        return f'killed by {signal.Signals(-code).name}'
    return lines[-1] if lines else '(no message)'
