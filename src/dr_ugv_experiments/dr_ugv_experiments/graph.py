"""The process graph: the installed node executables as separate processes on one DDS domain.

Each node runs from its install, found through the ament index exactly as ``ros2 run`` finds it::

    <prefix>/lib/<pkg>/<exe> --ros-args --params-file share/dr_ugv_bringup/config/common.yaml
        --params-file share/dr_ugv_bringup/config/<node>.yaml --params-file <overrides>.yaml
        -p use_sim_time:=true

with its own ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. :class:`Graph` starts the nodes
(all at once: the simulator waits for the others and the probe before t_0, so nothing misses period 0),
stops them with SIGINT and collects their exit codes and stderr; hosted, the same command lines run in one
``graph_host`` process (:mod:`.hosted`). :class:`Probe` is an in-process rclpy
node on the same domain that records topics and can publish, for tests and the benchmark.
"""
from __future__ import annotations

import ctypes
import functools
import os
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from dr_ugv_bag.rosio import topic_types
from dr_ugv_base.share import resolve
from dr_ugv_bringup.stack import LOCKSTEP_PROFILE, NODES, NodeSpec, publisher_count
from dr_ugv_experiments.domains import DomainClaim, claim_domain
from dr_ugv_experiments.hosted import Host, HostedNode
from dr_ugv_ros.interfaces import (
    resolved,
)
from dr_ugv_ros.node import LeanExecutor, StopRequest
from dr_ugv_ros.periods import PeriodClock

__all__ = ['LOCKSTEP_PROFILE', 'NODES', 'NodeResult', 'Graph', 'Probe', 'domain_id', 'die_with_parent',
           'batch_scheduling', 'LOCKSTEP_SLOTS', 'lockstep_cpu', 'lockstep_child']

PR_SET_PDEATHSIG = 1
_prctl = getattr(ctypes.CDLL(None, use_errno=True), 'prctl', None)     # Linux only
ABORT_WAIT_S = 5.0     # Graph.stop: from SIGABRT (stacks on stderr) to SIGKILL


def die_with_parent() -> None:
    """In a node's child process before exec (Linux): SIGTERM when the runner dies, so that a killed run or
    test never leaves its graph behind, publishing on a domain a later graph may use. Only a call of a
    function resolved beforehand: nothing that could wait on a lock another thread held at the fork."""
    if _prctl is not None and _prctl(PR_SET_PDEATHSIG, signal.SIGTERM) != 0:
        raise OSError(ctypes.get_errno(), 'prctl(PR_SET_PDEATHSIG)')


_BATCH = os.sched_param(0)     # made here, not in a forked child (see die_with_parent)


def batch_scheduling() -> None:
    """This process under SCHED_BATCH: a lockstep period is a chain of hand-offs between the node
    processes, and under the default policy every reader a publish wakes preempts the publisher in the
    middle of its period. A batch task does
    not preempt on wake-up: the publisher finishes its period, the reader runs on the other core or next.
    Throughput over latency, which is what a lockstep run wants (docs/performance.md); not for nodes paced
    by the wall clock."""
    os.sched_setscheduler(0, os.SCHED_BATCH, _BATCH)


# Where a lockstep graph's nodes run: slot i on CPU i mod (CPUs of the runner). A period's hand-offs go
# sim -> gate -> (planner) -> both controllers -> sim; consecutive stages get different CPUs, and so do the
# two controllers, which run in parallel. On 2 CPUs: sim, planner and left controller on one, gate and right
# controller on the other. Unpinned under SCHED_BATCH, a woken reader often waited behind its publisher on
# the same CPU while the other idled (docs/performance.md).
LOCKSTEP_SLOTS = {'diff_drive_sim': 0, 'sensor_gate': 1, 'pure_pursuit': 2, 'right_wheel_controller': 3,
                  'left_wheel_controller': 4, 'wheel_odometry': 5}


def lockstep_cpu(name: str) -> int | None:
    """The CPU a lockstep graph pins node ``name`` to (:data:`LOCKSTEP_SLOTS`); None: not pinned (a node
    not in the table, or a runner allowed only one CPU)."""
    cpus = sorted(os.sched_getaffinity(0))
    slot = LOCKSTEP_SLOTS.get(name)
    return None if slot is None or len(cpus) < 2 else cpus[slot % len(cpus)]


def lockstep_child(cpu: int | None = None) -> None:
    """A lockstep graph's node process before exec: :func:`die_with_parent`, :func:`batch_scheduling` and,
    given ``cpu``, pinned to it (with every thread it will make)."""
    die_with_parent()
    batch_scheduling()
    if cpu is not None:
        os.sched_setaffinity(0, (cpu,))


@functools.cache
def _own_claim() -> DomainClaim:
    return claim_domain()


def domain_id() -> int:
    """This process's DDS domain: $DR_UGV_DOMAIN_ID (a test's claimed one, or yours), else one this process
    claims on first use and holds until it exits (:mod:`.domains`)."""
    given = os.environ.get('DR_UGV_DOMAIN_ID')
    return int(given) if given else _own_claim().id


@dataclass
class NodeResult:
    name: str
    returncode: int | None
    stderr: str


class Graph:
    """Start node processes on one domain; stop them with SIGINT (context manager).

    ``use_sim_time`` is passed to every node. A ``lockstep`` graph (default: ``use_sim_time``) is tuned for
    throughput: its processes run under SCHED_BATCH, the stack's nodes pinned to CPUs
    (:func:`lockstep_child`), with the Fast DDS profile :data:`LOCKSTEP_PROFILE` (unless
    FASTRTPS_DEFAULT_PROFILES_FILE is set already). A ``hosted`` graph runs its nodes in one ``graph_host``
    process (:mod:`.hosted`), each with the command line, stop and exit code its own process would have;
    its stderr is the host's lines that name it."""

    def __init__(self, specs: list[NodeSpec], domain: int | DomainClaim | None = None,
                 use_sim_time: bool = True, lockstep: bool | None = None, hosted: bool = False):
        self.specs = specs
        # a claim's lock goes to every node process: the domain stays claimed until the last one exits
        self.held = (domain.fd,) if isinstance(domain, DomainClaim) and domain.fd is not None else ()
        if isinstance(domain, DomainClaim):
            domain = domain.id
        self.domain = domain_id() if domain is None else domain
        self.use_sim_time = use_sim_time
        self.lockstep = use_sim_time if lockstep is None else lockstep
        self.host: Host | None = None
        self.hosted = hosted
        self.procs: dict[str, tuple[subprocess.Popen, Any]] = {}
        self.results: dict[str, NodeResult] = {}
        self.tmp = tempfile.TemporaryDirectory(prefix='dr-ugv-graph-')

    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env.update(ROS_DOMAIN_ID=str(self.domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                   PYTHONUNBUFFERED='1')
        env.pop('ROS_STATIC_PEERS', None)
        if self.lockstep:
            env.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(resolve(LOCKSTEP_PROFILE)))
        return env

    def _spawn(self, spec: NodeSpec) -> None:
        err = tempfile.TemporaryFile(mode='w+')
        command = spec.command(self.use_sim_time, spec.write_overrides(self.tmp.name))
        setup = functools.partial(lockstep_child, lockstep_cpu(spec.name)) if self.lockstep \
            else die_with_parent
        proc = subprocess.Popen(command, env=self.env(), preexec_fn=setup, pass_fds=self.held,
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err)
        self.procs[spec.name] = (proc, err)

    def _spawn_host(self) -> None:
        err = tempfile.TemporaryFile(mode='w+')
        commands = {spec.name: (spec.package, spec.executable,
                                spec.command(self.use_sim_time, spec.write_overrides(self.tmp.name)))
                    for spec in self.specs}
        setup = functools.partial(lockstep_child, None) if self.lockstep else die_with_parent
        self.host = Host(commands, Path(self.tmp.name), self.env(), setup, err, self.held)
        for spec in self.specs:
            self.procs[spec.name] = (HostedNode(self.host, spec.name), err)

    def start(self, probe: Probe | None = None, timeout: float = 60.0) -> Graph:
        """Start every node at once; the simulator waits for the others (and the probe) before t_0.

        With a ``probe`` made with ``announce=False``, the probe's node appears (so the simulator may start)
        only once every probe subscription has matched the publisher of each graph node that publishes
        its topic: then no subscription of the probe misses a period, even a volatile one.
        """
        if self.hosted:
            self._spawn_host()
        else:
            for spec in self.specs:
                self._spawn(spec)
        if probe is not None and not probe.announced:
            names = {spec.name for spec in self.specs}
            want = {topic: publisher_count(topic, names) for topic in probe.subscriptions}
            deadline = time.monotonic() + timeout
            while not probe.matched(want):
                self.check_alive()
                if time.monotonic() > deadline:
                    raise TimeoutError(f'probe subscriptions not matched: {probe.unmatched(want)}')
                time.sleep(0.02)
            probe.announce()
        return self

    @property
    def names(self) -> list[str]:
        """The node processes started, in start order."""
        return list(self.procs)

    def pid(self, name: str) -> int:
        return self.procs[name][0].pid

    def check_alive(self) -> None:
        """RuntimeError (with the tail of its stderr) when a node process has exited."""
        for name, (proc, _) in self.procs.items():
            if proc.poll() is not None:
                raise RuntimeError(f'{name} exited with {proc.returncode}: {self.stderr(name)[-2000:]}')

    def stderr(self, name: str) -> str:
        err = self.procs[name][1]
        err.flush()
        err.seek(0)
        if self.host is None:
            return err.read()
        # a hosted node's lines name it; the host's own (a traceback of its main thread) go to every node
        tags = [f'[{n}]' for n in self.procs]
        return ''.join(line for line in err if f'[{name}]' in line or not any(t in line for t in tags))

    def poll(self) -> dict[str, int | None]:
        return {name: proc.poll() for name, (proc, _) in self.procs.items()}

    def alive(self, name: str) -> bool:
        return name in self.procs and self.procs[name][0].poll() is None

    def interrupt(self, names: list[str], timeout: float = 20.0) -> None:
        """SIGINT the running processes among ``names`` at once and wait (at most ``timeout`` s; 0: not at
        all) for them to exit; a process still running then is left to :meth:`stop`."""
        procs = [self.procs[n][0] for n in names if self.alive(n)]
        for proc in procs:
            proc.send_signal(signal.SIGINT)
        if not timeout:
            return
        deadline = time.monotonic() + timeout
        for proc in procs:
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> dict[str, NodeResult]:
        """Send ``sig`` to every process, wait, kill the ones that hang; exit codes and stderr.

        A process still running after ``timeout`` gets SIGABRT first, on which the nodes' faulthandler
        writes every thread's Python stack to stderr (where it hung), and SIGKILL if that does not end it."""
        for proc, _ in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(sig)
        deadline = time.monotonic() + timeout
        for name, (proc, _) in self.procs.items():
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.send_signal(signal.SIGABRT)
                try:
                    proc.wait(ABORT_WAIT_S)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
            self.results[name] = NodeResult(name, proc.returncode, self.stderr(name))
        if self.host is not None:          # its nodes have ended; the process follows (or is killed)
            try:
                self.host.wait(ABORT_WAIT_S)
            except subprocess.TimeoutExpired:
                self.host.proc.kill()
                self.host.wait()
        for err in {err for _, err in self.procs.values()}:
            err.close()
        self.procs.clear()
        self.tmp.cleanup()
        return self.results

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc) -> None:
        if self.procs:
            self.stop()


class Probe:
    """An rclpy node in this process, on ``domain``: records topics, publishes, answers messages.

    ``messages[topic]`` is the list of (receive time ns from perf_counter, message) in arrival order.
    Subscriptions keep every message (KEEP_ALL) and ask for the publisher's durability. Topics are named as
    the interface table names them; under ``namespace`` the probe reads and writes that stack's.
    """

    def __init__(self, topics: list[str] = (), domain: int | None = None, name: str = 'probe',
                 announce: bool = True, namespace: str = ''):
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id() if domain is None else domain,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.name = name
        self.announced = announce
        self.marker = None
        self.namespace = namespace
        self.node = rclpy.create_node(name if announce else f'{name}_listener', context=self.context,
                                      namespace=namespace or None)
        self.subscriptions: dict[str, Any] = {}
        self.lock = threading.Lock()
        self.messages: dict[str, list[tuple[int, Any]]] = {}
        self.types = topic_types()
        self.handlers: dict[str, list[Callable[[Any], None]]] = {}
        self.publishers: dict[str, Any] = {}
        for topic in topics:
            self.subscribe(topic)
        self.stop = StopRequest()
        self.executor = LeanExecutor(self.node, self.stop)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass

    def subscribe(self, topic: str, on_message: Callable[[Any], None] | None = None) -> None:
        """Record ``topic``; ``on_message`` (if given) is called for each message too (probe thread)."""
        if on_message:
            self.handlers.setdefault(topic, []).append(on_message)
        if topic in self.messages:
            return
        self.messages[topic] = []
        msg_type, qos = self.types[topic]
        sub_qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                             durability=qos.durability if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
                             else DurabilityPolicy.VOLATILE)

        def record(msg, topic=topic):
            with self.lock:
                self.messages[topic].append((time.perf_counter_ns(), msg))
            for handler in self.handlers.get(topic, ()):
                handler(msg)
        self.subscriptions[topic] = self.node.create_subscription(msg_type, resolved(topic, self.namespace),
                                                                  record, sub_qos)

    def matched(self, want: dict[str, int]) -> bool:
        """Every subscription has matched at least ``want[topic]`` publishers."""
        return not self.unmatched(want)

    def unmatched(self, want: dict[str, int]) -> list[str]:
        return [t for t, n in want.items() if self.subscriptions[t].get_publisher_count() < n]

    def announce(self) -> None:
        """Make the node named ``name`` appear (the simulator waits for it before t_0)."""
        if not self.announced:
            self.marker = rclpy.create_node(self.name, context=self.context, namespace=self.namespace or None)
            self.announced = True

    def publisher(self, topic: str):
        if topic not in self.publishers:
            msg_type, qos = self.types[topic]
            name = resolved(topic, self.namespace)
            self.publishers[topic] = self.node.create_publisher(msg_type, name, qos)
        return self.publishers[topic]

    def get(self, topic: str) -> list[Any]:
        with self.lock:
            return [m for _, m in self.messages[topic]]

    def since(self, topic: str, start: int) -> list[Any]:
        """The messages of ``topic`` from the ``start``-th on (a poll reads only what is new)."""
        with self.lock:
            return [m for _, m in self.messages[topic][start:]]

    def latest(self, topic: str) -> Any | None:
        with self.lock:
            received = self.messages[topic]
            return received[-1][1] if received else None

    def by_period(self, topic: str, period: float = 0.1) -> dict[int, Any]:
        """The messages of ``topic`` keyed by the period k of their header stamp (ValueError on a repeat)."""
        clock = PeriodClock(period)
        out: dict[int, Any] = {}
        for msg in self.get(topic):
            k = clock.index(msg.header.stamp)
            if k in out:
                raise ValueError(f'{topic}: period {k} published twice')
            out[k] = msg
        return out

    def wait_for(self, predicate: Callable[[], bool], timeout: float, graph: Graph | None = None,
                 what: str = 'condition') -> None:
        """Wait until ``predicate()``; TimeoutError after ``timeout`` s (or RuntimeError if a node died)."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if graph is not None:
                graph.check_alive()
            if time.monotonic() > deadline:
                raise TimeoutError(f'timed out after {timeout} s waiting for {what}')
            time.sleep(0.02)

    def wait_periods(self, topics: list[str], K: int, timeout: float, graph: Graph | None = None,
                     period: float = 0.1) -> None:
        """Wait until every topic has a message for each period 0…K−1: one period's messages come on
        several topics, from several publishers, in any order. (Periods are indexed only once a topic has
        K messages: indexing them all every poll took the GIL from the probe's thread for long.)"""
        def done() -> bool:
            with self.lock:
                if any(len(self.messages[t]) < K for t in topics):
                    return False
            return all(set(range(K)) <= self.by_period(t, period).keys() for t in topics)
        try:
            self.wait_for(done, timeout, graph, f'periods 0…{K - 1} on {", ".join(topics)}')
        except TimeoutError as exc:
            missing = {t: sorted(set(range(K)) - self.by_period(t, period).keys()) for t in topics}
            held = '; '.join(f'{t}: {len(ks)} missing from {ks[0]}' for t, ks in missing.items() if ks)
            raise TimeoutError(f'{exc} ({held})') from None

    def close(self) -> None:
        self.stop.requested = True
        self.executor.wake()
        self.thread.join(timeout=2.0)
        rclpy.try_shutdown(context=self.context)
        if self.marker is not None:
            self.marker.destroy_node()
        self.node.destroy_node()

    def __enter__(self) -> Probe:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
