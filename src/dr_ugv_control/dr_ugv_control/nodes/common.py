"""ROS 2 plumbing shared by every dr-ugv node: QoS, validated parameters, period stamps, counters, main().

Nothing here computes control: it turns parameters into validated Python values, stamps into period
indices k and back (t_k = k T, exact in integer nanoseconds), counters into diagnostic_msgs, and runs a
node until SIGINT/SIGTERM. The other packages import it from ``dr_ugv_control.nodes.common``.
"""
from __future__ import annotations

import faulthandler
import gc
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from contextlib import contextmanager

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidHandle, InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from dr_ugv_control.names import HELD_REPORTS, PUBLISH_COUNTS

__all__ = ['STREAM_QOS', 'SENSOR_QOS', 'LOCKSTEP_QOS', 'RELIABLE_QOS', 'LATCHED_QOS', 'TF_QOS', 'CLOCK_QOS',
           'REPORT_QOS', 'PUBLISH_COUNTS', 'HELD_REPORTS', 'ConfigError', 'Params', 'PeriodClock', 'Counters',
           'InOrder', 'LeanExecutor', 'PublishCounts', 'StopSignal', 'follow_no_clock', 'quaternion_to_yaw',
           'run_node']

# Every topic is reliable, and its depth is how far back a writer can resend a sample a reader missed on
# the transport (and what a late transient-local subscriber gets): 1000 periods are 1.25 s of wall time at
# 80x real time; at 100 a test's probe lost bursts of ~50 periods (docs/architecture.md, QoS).
DEPTH = 1000
# Every stream of the stack (per-period and per-sample topics, analysis outputs, /clock): reliable and
# transient local, keep last DEPTH. Not rclpy's qos_profile_sensor_data (best effort, keep last 5): no
# lockstep period may be lost. Transient local because a subscriber's side of a match can complete before
# the publisher's: a volatile writer then drops the first samples for a reader that had already matched it
# (a recorder or probe missed period 0 of a volatile topic on a loaded machine); a durable one resends
# them. A best-effort or volatile subscriber still matches.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The names the nodes use, by topic family; one profile (docs/architecture.md, QoS).
SENSOR_QOS = LOCKSTEP_QOS = RELIABLE_QOS = TF_QOS = CLOCK_QOS = STREAM_QOS
# Published once and kept for late subscribers (/path).
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# A statement whose newest value is all that matters (/publish_counts, /recorder/progress, the run outcome):
# kept for a subscriber that matches late.
REPORT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)

# A stamp counts as period k when it is within this of k T (ns); stamps made by PeriodClock are exact.
STAMP_TOLERANCE_NS = 1000


class ConfigError(Exception):
    """A parameter that stops the node at start-up; the message names the parameter."""

    def __init__(self, node: str, message: str):
        super().__init__(message)
        self.node = node


class Params:
    """Declare read-only parameters with descriptors and ranges, and validate them once at start-up.

    Every getter declares the parameter (so ``ros2 param describe`` shows its description and range),
    reads the value from the overrides (YAML ``--params-file`` or ``-p``) and raises :class:`ConfigError`
    with one message naming the parameter when the value is of the wrong type or out of range.
    """

    def __init__(self, node: Node):
        self.node = node

    def error(self, name: str, message: str) -> ConfigError:
        return ConfigError(self.node.get_name(), f"parameter '{name}': {message}")

    def _declare(self, name: str, default, descriptor: ParameterDescriptor, kind: str):
        descriptor.name = name
        descriptor.read_only = True
        try:
            return self.node.declare_parameter(name, default, descriptor).value
        except InvalidParameterTypeException as err:
            raise self.error(name, f'must be {kind} ({descriptor.description}); {err}') from None
        except InvalidParameterValueException:
            given = self.node._parameter_overrides.get(name)
            value = given.value if given is not None else default
            raise self.error(name, f'{value!r} is out of range {_range_text(descriptor)} '
                                   f'({descriptor.description})') from None

    def double(self, name: str, default: float, description: str, low: float = -math.inf,
               high: float = math.inf, low_open: bool = False, finite: bool = True) -> float:
        """A double in [low, high] ((low, high] with ``low_open``); finite unless ``finite`` is False."""
        rng = [FloatingPointRange(from_value=float(low), to_value=float(high))] \
            if (low, high) != (-math.inf, math.inf) else []
        value = self._declare(name, float(default), ParameterDescriptor(
            description=description, floating_point_range=rng), 'a double (write 3.0, not 3)')
        if math.isnan(value) or (finite and math.isinf(value)):
            raise self.error(name, f'must be a finite number, got {value} ({description})')
        if low_open and value <= low:
            raise self.error(name, f'must be > {low}, got {value} ({description})')
        return value

    def integer(self, name: str, default: int, description: str, low: int, high: int) -> int:
        return self._declare(name, int(default), ParameterDescriptor(
            description=description, integer_range=[IntegerRange(from_value=low, to_value=high, step=1)]),
            'an integer')

    def string(self, name: str, default: str, description: str, choices: Sequence[str] | None = None) -> str:
        constraints = f'one of: {", ".join(choices)}' if choices else ''
        value = self._declare(name, default, ParameterDescriptor(
            description=description, additional_constraints=constraints), 'a string')
        if choices and value not in choices:
            raise self.error(name, f'unknown value {value!r} (expected {constraints})')
        return value

    def boolean(self, name: str, default: bool, description: str) -> bool:
        return self._declare(name, bool(default), ParameterDescriptor(description=description),
                             'true or false')

    def strings(self, name: str, description: str) -> list[str]:
        """A list of strings, empty when not given."""
        descriptor = ParameterDescriptor(name=name, description=description, read_only=True)
        try:
            value = self.node.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor).value
        except InvalidParameterTypeException as err:
            raise self.error(name, f'must be a list of strings ({description}); {err}') from None
        return list(value or [])

    def doubles(self, name: str, default: Sequence[float], description: str) -> list[float]:
        """A non-empty list of finite doubles."""
        value = self._declare(name, [float(v) for v in default], ParameterDescriptor(
            description=description), 'a list of doubles (write [1.0, 2.0])')
        values = [float(v) for v in value]
        if not values or not all(math.isfinite(v) for v in values):
            raise self.error(name, f'must be a non-empty list of finite numbers, got {values} '
                                   f'({description})')
        return values

    @contextmanager
    def core(self, names: str):
        """Turn a core ValueError raised while building from the parameters ``names`` into a ConfigError."""
        try:
            yield
        except ValueError as err:
            raise ConfigError(self.node.get_name(), f'parameter {names}: {err}') from None


def _range_text(descriptor: ParameterDescriptor) -> str:
    if descriptor.floating_point_range:
        r = descriptor.floating_point_range[0]
        return f'[{r.from_value}, {r.to_value}]'
    if descriptor.integer_range:
        r = descriptor.integer_range[0]
        return f'[{r.from_value}, {r.to_value}]'
    return ''


class PeriodClock:
    """The fast grid t_k = k T: period index <-> builtin_interfaces/Time, exactly, in integer ns."""

    def __init__(self, period: float):
        self.period = float(period)
        self.period_ns = round(self.period * 1e9)
        if self.period_ns <= 0:
            raise ValueError(f'period must be >= 1 ns, got {period!r}')

    def stamp(self, k: int) -> Time:
        """t_k as a message stamp."""
        ns = k * self.period_ns
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def index(self, stamp: Time) -> int | None:
        """The period k of a stamp, or None when the stamp is off the grid (more than 1 us from k T)."""
        return self.index_ns(stamp.sec * 1_000_000_000 + stamp.nanosec)

    def index_ns(self, ns: int) -> int | None:
        """:meth:`index` of a time in integer ns."""
        k = (ns + self.period_ns // 2) // self.period_ns
        return k if abs(ns - k * self.period_ns) <= STAMP_TOLERANCE_NS else None

    def floor_index(self, ns: int) -> int:
        """The last period k with k T <= ns (for a clock reading in ns)."""
        return ns // self.period_ns

    def seconds(self, k: int) -> float:
        return k * self.period_ns * 1e-9


class InOrder:
    """Exactly-once, in-order acceptance of stamped inputs (docs/architecture.md).

    ``check(k)``: 'new' for a period not yet processed (after ``done`` = last processed period), 'old'
    for one before it (rejected, out of order), 'repeat' for the last processed period itself or one
    already buffered (ignored).
    """

    def __init__(self):
        self.done: int | None = None

    def check(self, k: int, buffered: Iterable[int] = ()) -> str:
        if self.done is not None and k < self.done:
            return 'old'
        if (self.done is not None and k == self.done) or k in buffered:
            return 'repeat'
        return 'new'


class Counters:
    """Named counters published as one diagnostic_msgs/DiagnosticStatus on /diagnostics.

    Publication is driven by the period index, not by a timer, so that in lockstep the diagnostics are
    part of the deterministic output: once per ``every_s`` seconds of stamps, stamped t_k.
    """

    WARN_KEYS = ('rejected_nonfinite', 'rejected_out_of_order', 'rejected_off_grid', 'stale')

    def __init__(self, node: Node, clock: PeriodClock, every_s: float, keys: Sequence[str]):
        self.node = node
        self.clock = clock
        self.values: dict[str, float] = {key: 0 for key in keys}
        self.every = max(1, round(every_s / clock.period)) if every_s > 0 else 0
        self._last_slot: int | None = None
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE_QOS)

    def inc(self, key: str, n: int = 1) -> None:
        self.values[key] = self.values.get(key, 0) + n

    def tick(self, k: int, extra: Callable[[], dict[str, float | str]] | None = None,
             force: bool = False) -> None:
        """Publish when period k starts a new diagnostics slot (k // every increased), or if ``force``."""
        if not self.every:
            return
        slot = k // self.every
        if not force and self._last_slot is not None and slot <= self._last_slot:
            return
        self._last_slot = slot
        values = dict(self.values)
        if extra:
            values.update(extra())
        warn = any(values.get(key, 0) for key in self.WARN_KEYS)
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
            name=self.node.get_fully_qualified_name(), hardware_id='dr_ugv',
            message='inputs rejected (see values)' if warn else 'ok',
            values=[KeyValue(key=key, value=_fmt(v)) for key, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.clock.stamp(k)
        self._pub.publish(msg)


def _fmt(value) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def follow_no_clock(node: Node, why: str) -> None:
    """For a node that never reads its clock: set ``use_sim_time`` false, so that it does not follow /clock.

    With use_sim_time, rclpy subscribes the node to /clock and wakes it every period to move a clock
    nothing reads: in lockstep, a callback per period per node in the middle of the critical path.
    """
    if node.get_parameter('use_sim_time').value:
        node.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        node.get_logger().info(f'use_sim_time set to false: {why}')


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad) of a ROS quaternion (x, y, z, w): message translation, REP-103."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class LeanExecutor:
    """A single-threaded executor for one node with a fraction of rclpy's per-callback overhead.

    rclpy's SingleThreadedExecutor rebuilds its wait set and wraps every callback in a Task on each
    wake-up (~0.35 ms per message hop here); in lockstep that cost is paid on every hop of every period.
    This one reuses the wait set, drains every ready subscription and calls the callbacks directly.
    It serves subscriptions, timers, guard conditions and services (the parameter services, so
    ``ros2 param`` works); waitables (QoS event handlers: incompatible-QoS warnings) are not served.
    Callbacks run in arrival order per topic, which is all the nodes rely on (they buffer by stamp).
    With a :class:`StopSignal`, a signal ends the spin between callbacks, never inside one.
    """

    WAKE_NS = 200_000_000   # re-check the context at least this often
    REFRESH = 100           # wake-ups between re-reads of the node's entity lists

    def __init__(self, node: Node, stop: StopSignal | None = None):
        self.node = node
        self.context = node.context
        self.stop = stop

    def spin(self, until: Callable[[], bool] | None = None) -> None:
        """Run until a stop is requested, ``until()`` is true (checked at every wake-up) or the context is
        shut down: then ExternalShutdownException."""
        node, ctx, stop = self.node, self.context, self.stop
        wait_set, shape, age = None, None, self.REFRESH
        try:
            while ctx.ok() and not (stop and stop.requested) and not (until and until()):
                if age >= self.REFRESH:   # the entity lists, re-read now and then (nodes make them at start)
                    age = 0
                    subs = list(node.subscriptions)
                    timers = [t for t in node.timers if not t.is_canceled()]
                    guards = list(node.guards)
                    services = list(node.services)
                age += 1
                if timers and any(t.is_canceled() for t in timers):
                    timers = [t for t in timers if not t.is_canceled()]
                if shape != (len(subs), len(guards), len(timers), len(services)):
                    shape = (len(subs), len(guards), len(timers), len(services))
                    wait_set = _rclpy.WaitSet(len(subs), len(guards), len(timers), 0, len(services), 0,
                                              ctx.handle)
                wait_set.clear_entities()
                for sub in subs:
                    wait_set.add_subscription(sub.handle)
                for guard in guards:
                    wait_set.add_guard_condition(guard.handle)
                for tmr in timers:
                    wait_set.add_timer(tmr.handle)
                for srv in services:
                    wait_set.add_service(srv.handle)
                wait_set.wait(self.WAKE_NS)
                if not ctx.ok() or (stop and stop.requested):
                    break
                ready = wait_set.get_ready_entities('timer')
                for tmr in timers:
                    if tmr.handle.pointer in ready and tmr.handle.is_timer_ready():
                        tmr.handle.call_timer()
                        tmr.callback()
                ready = wait_set.get_ready_entities('subscription')
                for sub in subs:
                    if sub.handle.pointer in ready:
                        while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                            sub.callback(taken[0])
                ready = wait_set.get_ready_entities('guard_condition')
                for guard in node.guards:
                    if guard.handle.pointer in ready and guard.callback:
                        guard.callback()
                ready = wait_set.get_ready_entities('service')
                for srv in services:
                    if srv.handle.pointer in ready:
                        request, header = srv.handle.service_take_request(srv.srv_type.Request)
                        if header is not None:
                            srv.send_response(srv.callback(request, srv.srv_type.Response()), header)
        except (_rclpy.RCLError, RuntimeError, InvalidHandle):
            if ctx.ok():   # not a shutdown race (SIGINT while taking a message): a real error
                raise
        raise ExternalShutdownException()


class PublishCounts:
    """How many messages each publisher of a node published, reported on :data:`PUBLISH_COUNTS` when the node
    stops, so that a recorder can prove it holds every message (docs/architecture.md, run integrity).

    Publishers made inside :meth:`counting` (the node's construction: a latched message may go out there)
    have their ``publish`` counted, but /parameter_events. The report is a DiagnosticArray stamped with the
    newest stamp the node published, one status named after the node with a value per topic;
    :meth:`report` then waits (bounded) until the recorder confirms it holds them all, so that nothing is
    lost with the node's writers. (DDS acknowledgements cannot say it: a lockstep graph's writers do not
    wait for positive ACKs, but the one of /publish_counts.)
    """

    def __init__(self):
        self.counts: dict[str, int] = {}
        self.last_ns = 0
        self.node: Node | None = None
        self._pub = None

    @contextmanager
    def counting(self):
        """Count the publications of every publisher made in this block (by any node of the process)."""
        make = Node.create_publisher

        def create_publisher(node, *args, **kwargs):
            pub = make(node, *args, **kwargs)
            if pub.topic_name != '/parameter_events':
                self._count(pub)
            return pub
        Node.create_publisher = create_publisher
        try:
            yield self
        finally:
            Node.create_publisher = make

    def attach(self, node: Node) -> None:
        """The node that reports (its name, its publisher of the report)."""
        self.node = node
        self._pub = node.create_publisher(DiagnosticArray, PUBLISH_COUNTS, REPORT_QOS)

    def _count(self, pub) -> None:
        topic, publish = pub.topic_name, pub.publish
        self.counts.setdefault(topic, 0)

        def counted(msg) -> None:
            publish(msg)
            self.counts[topic] += 1
            header = getattr(msg, 'header', None)
            stamp = header.stamp if header is not None else getattr(msg, 'clock', None)
            if stamp is not None:
                self.last_ns = max(self.last_ns, stamp.sec * 1_000_000_000 + stamp.nanosec)
        pub.publish = counted

    def message(self) -> DiagnosticArray:
        values = [KeyValue(key=t, value=str(n)) for t, n in sorted(self.counts.items())]
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=self.node.get_fully_qualified_name(),
                                  hardware_id='dr_ugv', message='messages published per topic', values=values)
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = Time(sec=self.last_ns // 1_000_000_000, nanosec=self.last_ns % 1_000_000_000)
        return msg

    def report(self, timeout: float) -> bool:
        """Publish the counts, then wait at most ``timeout`` s: where a recorder records the graph (it
        publishes :data:`HELD_REPORTS`), until it says it holds every message the counts name; else until
        the counts are acknowledged by their readers. False (and a warning) if not."""
        from rclpy.duration import Duration
        self._pub.publish(self.message())
        name = self.node.get_fully_qualified_name()
        if not self.node.count_publishers(HELD_REPORTS):
            return self._pub.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9)))
        held: set[str] = set()
        sub = self.node.create_subscription(DiagnosticStatus, HELD_REPORTS,
                                            lambda m: held.update(v.key for v in m.values), REPORT_QOS)
        wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, self.node.context.handle)
        deadline = time.monotonic() + timeout
        while name not in held and time.monotonic() < deadline:
            wait_set.clear_entities()
            wait_set.add_subscription(sub.handle)
            wait_set.wait(int(min(0.1, max(0.0, deadline - time.monotonic())) * 1e9))
            while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                sub.callback(taken[0])
        if name not in held:
            self.node.get_logger().warn(f'the recorder did not confirm within {timeout} s that it holds '
                                        'every message this node published')
        return name in held


class StopSignal:
    """SIGINT and SIGTERM as a stop request that the executor serves between callbacks.

    rclpy's own handlers shut the context down from another thread at once, possibly while a callback is
    halfway through a period's messages (the simulator's odometry out, its /clock not) or inside a DDS
    call. Here the Python handler (run in the main thread, between bytecodes) only sets a flag; the
    callbacks of the executor's current wake-up complete, the spin ends there (or at the next wake-up,
    within ``LeanExecutor.WAKE_NS``), and the node is torn down in order.
    """

    def __init__(self):
        self.requested = False
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._request)

    def _request(self, *_) -> None:
        self.requested = True


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """init, build the node, spin until SIGINT/SIGTERM, clean up; the exit code for ``sys.exit``.

    A :class:`ConfigError` at start-up is logged as one FATAL line naming the parameter (exit code 2).
    SIGINT and SIGTERM are a :class:`StopSignal`: the spin ends between callbacks, a clean exit (code 0),
    after the node's :class:`PublishCounts` are reported (and, with a recorder, confirmed held).
    """
    faulthandler.enable()    # a crash in the DDS layer leaves a Python stack on stderr
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignal()
    node = None
    counts = PublishCounts()
    try:
        with counts.counting():
            node = factory()
        counts.attach(node)
        # Move everything made at start-up (numpy, scipy, python-control, the node) out of the collector's
        # generations: a full collection would otherwise scan it, a pause of tens of ms in a lockstep hop.
        gc.collect()
        gc.freeze()
        LeanExecutor(node, stop).spin()
    except ConfigError as err:
        rclpy.logging.get_logger(err.node).fatal(str(err))
        return 2
    except ExternalShutdownException:
        pass
    finally:
        if counts.node is not None and node.context.ok():
            counts.report(REPORT_WAIT_S)
        watchdog = _teardown_watchdog()
        if node is not None:
            closing = getattr(node, 'on_shutdown', None)
            if closing:
                closing()
            node.destroy_node()
        rclpy.try_shutdown()
        watchdog.cancel()
        faulthandler.cancel_dump_traceback_later()
    return 0


TEARDOWN_S = 5.0
# At most this long (s) for the recorder to confirm it holds what a stopping node published.
REPORT_WAIT_S = 5.0


def _teardown_watchdog() -> threading.Timer:
    """The node's work is over; if the DDS teardown (rcl_node_fini) hangs, as it rarely does when every
    node of a graph stops at once, print the stacks and end the process after ``TEARDOWN_S`` (exit code 0:
    nothing is lost). A hung call that holds the GIL keeps that timer thread from running: then
    faulthandler's own C thread prints the stacks and ends the process with exit code 1 after twice that."""
    def expire() -> None:
        sys.stderr.write(f'WARN: DDS teardown did not finish in {TEARDOWN_S} s; exiting. Stacks:\n')
        faulthandler.dump_traceback(all_threads=True)
        sys.stderr.flush()
        os._exit(0)
    faulthandler.dump_traceback_later(2 * TEARDOWN_S, exit=True)
    timer = threading.Timer(TEARDOWN_S, expire)
    timer.daemon = True
    timer.start()
    return timer
