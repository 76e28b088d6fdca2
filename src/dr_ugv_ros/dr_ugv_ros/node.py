"""Running a node: the lean executor, stop signals, publish counts at the stop, the teardown watchdog.

:func:`run_node` is every node's ``main``: init, build, spin until SIGINT/SIGTERM, report what was
published, tear down. The executor and the wait sets use rclpy's C layer (``rclpy.impl``) directly: rclpy's
own executor rebuilds its wait set and wraps each callback in a task on every wake-up, a cost paid on every
hop of every lockstep period.
"""
from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.event_handler import EventHandler
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Task
from rclpy.waitable import NumberOfEntities

from .endpoints import publisher, subscription
from .interfaces import BY_NAME, HELD_REPORTS, PUBLISH_COUNTS
from .params import ConfigError
from .periods import stamp_ns

__all__ = ['LeanExecutor', 'PublishCounts', 'RetryElsewhere', 'StopRequest', 'StopSignal', 'build_node',
           'follow_no_clock', 'freeze_start_up', 'node_main', 'run_node', 'serve_node', 'stop_node',
           'EX_TEMPFAIL', 'REPORT_WAIT_S', 'TEARDOWN_S']

TEARDOWN_S = 5.0
# At most this long (s) for the recorder to confirm it holds what a stopping node published.
REPORT_WAIT_S = 5.0
# sysexits.h: a temporary failure, which may not recur when tried again (elsewhere)
EX_TEMPFAIL = 75


class RetryElsewhere(RuntimeError):
    """Raised from a node's callback: its work cannot be done here (say, another graph shares its DDS
    domain), and may be done elsewhere. The node is stopped and torn down in order; its process exits with
    :data:`EX_TEMPFAIL` after one ERROR line with the message."""


def follow_no_clock(node: Node, why: str) -> None:
    """For a node that never reads its clock: set ``use_sim_time`` false, so that it does not follow /clock.

    With use_sim_time, rclpy subscribes the node to /clock and wakes it every period to move a clock
    nothing reads: in lockstep, a callback per period per node in the middle of the critical path.
    """
    if node.get_parameter('use_sim_time').value:
        node.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        node.get_logger().info(f'use_sim_time set to false: {why}')


class _Member:
    """A node an executor serves: its stop flag and its entities, with their handles read once (rclpy's
    ``handle`` is a property: a Python call per entity per wake-up) and re-read now and then."""

    def __init__(self, node: Node, stop):
        self.node, self.stop, self.context = node, stop, node.context
        self.changed = False        # a service call may have changed its entities: read them again
        self.read()

    def read(self) -> None:
        node = self.node
        self.subs = [(s.handle, s.handle.pointer, s.msg_type, s.raw, s.callback) for s in node.subscriptions]
        self.timers = list(node.timers)      # a cancelled one too, as rclpy's: rcl skips it, a reset wakes it
        self.guards = [(g.handle, g.handle.pointer, g.callback) for g in node.guards]
        self.services = [(s.handle, s.handle.pointer, s) for s in node.services]
        # action servers and clients; not the QoS event handlers of every endpoint (warnings only)
        self.waitables = [w for w in node.waitables if not isinstance(w, EventHandler)]

    def stopped(self) -> bool:
        return bool(self.stop and self.stop.requested)

    def add_to(self, wait_set, services: bool) -> None:
        """Its entities into the wait set; its services (parameters, lifecycle) only if ``services``."""
        for handle, *_ in self.subs:
            wait_set.add_subscription(handle)
        for handle, *_ in self.guards:
            wait_set.add_guard_condition(handle)
        for tmr in self.timers:
            wait_set.add_timer(tmr.handle)
        if services:
            for handle, *_ in self.services:
                wait_set.add_service(handle)
        for waitable in self.waitables:
            waitable.add_to_wait_set(wait_set)

    def serve(self, ready: dict[str, list], wait_set, tasks) -> bool:
        """Every callback the wake-up made ready: each subscription drained, in arrival order; a ready
        waitable's work handed to ``tasks`` (rclpy runs it as a task too). Whether a waitable was ready."""
        # each kind looked at only when some entity of it is ready (most wake-ups: one subscription)
        if timers := ready['timer']:
            for tmr in self.timers:
                if tmr.handle.pointer in timers and tmr.handle.is_timer_ready():
                    tmr.handle.call_timer()
                    tmr.callback()
        if subs := ready['subscription']:
            for handle, pointer, msg_type, raw, callback in self.subs:
                if pointer in subs:
                    while (taken := handle.take_message(msg_type, raw)) is not None:
                        callback(taken[0])
        if guards := ready['guard_condition']:
            for _, pointer, callback in self.guards:
                if pointer in guards and callback:
                    callback()
        for handle, pointer, srv in self.services if ready['service'] else ():
            if pointer in ready['service']:
                request, header = handle.service_take_request(srv.srv_type.Request)
                if header is not None:
                    srv.send_response(srv.callback(request, srv.srv_type.Response()), header)
                    self.changed = True     # a lifecycle transition makes and destroys entities
        if self.changed:        # the waitables may be gone: read again first (their work waits a wake-up)
            return False
        ready_waitables = [w for w in self.waitables if w.is_ready(wait_set)]
        for waitable in ready_waitables:
            tasks(waitable.execute, waitable.take_data())
        return bool(ready_waitables)


class LeanExecutor:
    """A single-threaded executor for a node (or several) with a fraction of rclpy's per-callback overhead.

    rclpy's SingleThreadedExecutor rebuilds its wait set and wraps every callback in a Task on each
    wake-up; in lockstep that cost is paid on every hop of every period (docs/performance.md).
    This one reuses the wait set, drains every ready subscription and calls the callbacks directly.
    It serves subscriptions, timers, guard conditions, services (the parameter services, so ``ros2 param``
    works) and action servers (waitables, whose work and callbacks run as rclpy :class:`Task` s, stepped
    after each wake-up: a goal's execute coroutine waits there for the node to end it); the QoS event
    handlers (incompatible-QoS warnings) are not served.
    Callbacks run in arrival order per topic, which is all the nodes rely on (they buffer by stamp).
    With a :class:`StopSignal`, a signal ends the spin between callbacks, never inside one.

    Several nodes (:meth:`add`, each with its stop; one context, or one each) share one wait set and one
    thread: a lockstep hop from one to the next is then no thread hand-off. A node whose stop is requested,
    whose context is shut down or whose callback raises leaves the executor through :meth:`leave`; the
    others are served on. The spin ends when no node is left. :meth:`wake` (from any thread) ends the
    current wait at once: a stop requested from outside is served then, not at the next wake-up.
    """

    WAKE_NS = 200_000_000   # re-check the contexts and stops at least this often
    REFRESH = 100           # wake-ups between re-reads of the nodes' entity lists
    # The services (parameters, lifecycle: eleven a managed node) are waited on at most this often: adding
    # them to every wait of a lockstep hop was a tenth of a host's CPU; a request waits at most twice this.
    SERVICE_NS = 50_000_000

    def __init__(self, node: Node | None = None, stop: StopRequest | None = None):
        self.members: list[_Member] = []
        self._changed = True    # the members changed: the wait set is to be made again
        self._wake = None       # the guard condition of wake(), made with the first wait set
        self.tasks: list[Task] = []
        if node is not None:
            self.add(node, stop)

    def add(self, node: Node, stop) -> None:
        self.members.append(_Member(node, stop))
        self._changed = True
        node.executor = self         # an action server schedules its goals' execution on it

    def add_node(self, node: Node) -> bool:
        """rclpy's hook, called by ``node.executor = self`` (:meth:`add` has added it)."""
        return True

    def remove_node(self, node: Node) -> None:
        """rclpy's hook, called when the node moves to another executor (a node leaves by :meth:`leave`)."""

    def create_task(self, callback, *args, **kwargs) -> Task:
        """rclpy's executor API: run ``callback`` (a coroutine function: stepped until done) in the spin."""
        task = Task(callback, args, kwargs, executor=self)
        self.tasks.append(task)
        return task

    def _step_tasks(self) -> None:
        """Step every pending task once (a new one made meanwhile too); an exception of one is raised."""
        i = 0
        while i < len(self.tasks):          # one made meanwhile (a future's done callback) is appended
            task, i = self.tasks[i], i + 1
            if not task.done():
                task()
                if task.exception() is not None:
                    raise task.exception()
        self.tasks = [t for t in self.tasks if not t.done()]

    def wake(self) -> None:
        """End the executor's current wait (its stops are looked at then)."""
        if self._wake is not None:
            self._wake.trigger_guard_condition()

    def leave(self, node: Node, error: BaseException | None) -> None:
        """``node`` is no longer served: its stop was requested, its context shut down, or a callback of it
        raised ``error``. One node's executor ends its spin there and raises the error; a host of several
        overrides this to stop that node alone."""
        if error is not None:
            raise error

    def spin(self, until: Callable[[], bool] | None = None) -> None:
        """Run until no node is left to serve or ``until()`` is true (checked at every wake-up); then
        ExternalShutdownException."""
        wait_set, age, idle, services_at = None, 0, True, 0
        while True:
            age += 1
            refresh = age >= self.REFRESH     # nodes make their entities at start; re-read now and then
            if not self._prune(contexts=idle or refresh) or (until and until()):
                break
            if refresh:
                age, wait_set = 0, None
                for member in self.members:
                    member.read()
            if wait_set is None or self._changed:     # sized for every entity: a cancelled timer leaves room
                self._changed = False
                sizes = [sum(len(getattr(m, kind)) for m in self.members)
                         for kind in ('subs', 'guards', 'timers', 'services')]
                extra = sum((w.get_num_entities() for m in self.members for w in m.waitables),
                            NumberOfEntities())
                context = self.members[0].context.handle
                wait_set = _rclpy.WaitSet(
                    sizes[0] + extra.num_subscriptions, sizes[1] + 1 + extra.num_guard_conditions,
                    sizes[2] + extra.num_timers, extra.num_clients, sizes[3] + extra.num_services,
                    extra.num_events, context)
                if self._wake is None:
                    self._wake = _rclpy.GuardCondition(context)
            wait_set.clear_entities()
            wait_set.add_guard_condition(self._wake)
            now = time.monotonic_ns()
            services = now - services_at >= self.SERVICE_NS
            if services:
                services_at = now
            for member in self.members:
                member.add_to(wait_set, services)
            wait_set.wait(self.WAKE_NS if services else self.SERVICE_NS)
            ready = {kind: wait_set.get_ready_entities(kind)
                     for kind in ('timer', 'subscription', 'guard_condition', 'service')}
            idle = not any(ready.values())
            if not self._prune(contexts=idle):
                break
            for member in list(self.members):
                try:
                    idle &= not member.serve(ready, wait_set, self.create_task)
                    if member.changed:
                        member.changed, self._changed = False, True
                        member.read()
                    if self.tasks:
                        self._step_tasks()
                except (_rclpy.RCLError, RuntimeError, InvalidHandle) as err:
                    # a shutdown race (SIGINT while taking a message) is an end; else a real error
                    self._drop(member, err if member.context.ok() else None)
                except Exception as err:
                    self._drop(member, err)
        raise ExternalShutdownException()

    def _prune(self, contexts: bool) -> bool:
        """Let the nodes whose stop was requested leave, and with ``contexts`` those whose context was shut
        down (read now and then: a shutdown in the midst of a callback ends it as a shutdown race);
        whether any is left."""
        for member in [m for m in self.members if m.stopped() or (contexts and not m.context.ok())]:
            self._drop(member, None)
        return bool(self.members)

    def _drop(self, member: _Member, error: BaseException | None) -> None:
        self.members.remove(member)
        self._changed = True
        self.leave(member.node, error)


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
        """The node that reports (its name, its publisher of the report); a managed node's later configures
        have their publishers counted too (:meth:`adopt`)."""
        self.node = node
        self._pub = publisher(node, PUBLISH_COUNTS, DiagnosticArray)
        if hasattr(node, 'publish_counts'):
            node.publish_counts = self

    def adopt(self, node: Node) -> None:
        """Count the publications of every publisher of ``node`` not counted yet (a managed node's configure,
        after the start-up)."""
        for pub in node.publishers:
            if pub is not self._pub and pub.topic_name != '/parameter_events' and \
                    not getattr(pub, 'counted', False):
                self._count(pub)

    def _count(self, pub) -> None:
        pub.counted = True
        topic, publish = pub.topic_name, pub.publish
        self.counts.setdefault(topic, 0)

        def counted(msg) -> None:
            publish(msg)
            self.counts[topic] += 1
            header = getattr(msg, 'header', None)
            stamp = header.stamp if header is not None else getattr(msg, 'clock', None)
            if stamp is not None:
                self.last_ns = max(self.last_ns, stamp_ns(stamp))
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
        if not self.node.count_publishers(self.node.resolve_topic_name(BY_NAME[HELD_REPORTS].relative)):
            return self._pub.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9)))
        held: set[str] = set()
        sub = subscription(self.node, HELD_REPORTS, DiagnosticStatus,
                           lambda m: held.update(v.key for v in m.values))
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


class StopRequest:
    """A node's stop flag: ``requested`` set (from any thread), a :class:`LeanExecutor` serving the node lets
    it leave between callbacks (at once after its ``wake()``)."""

    requested = False


class StopSignal(StopRequest):
    """SIGINT and SIGTERM as a stop request that the executor serves between callbacks.

    rclpy's own handlers shut the context down from another thread at once, possibly while a callback is
    halfway through a period's messages (the simulator's odometry out, its /clock not) or inside a DDS
    call. Here the Python handler (run in the main thread, between bytecodes) only sets a flag; the
    callbacks of the executor's current wake-up complete, the spin ends there (or at the next wake-up,
    within ``LeanExecutor.WAKE_NS``), and the node is torn down in order.
    """

    def __init__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._request)

    def _request(self, *_) -> None:
        self.requested = True


def run_node(factory: Callable[[], Node], args: list[str] | None = None, report_counts: bool = True) -> int:
    """init, build the node, spin until SIGINT/SIGTERM, clean up; the exit code for ``sys.exit``.

    A :class:`ConfigError` at start-up is logged as one FATAL line naming the parameter (exit code 2), a
    :class:`RetryElsewhere` as one ERROR line (exit code :data:`EX_TEMPFAIL`).
    SIGINT and SIGTERM are a :class:`StopSignal`: the spin ends between callbacks, a clean exit (code 0).
    Then :func:`serve_node`'s stop sequence: drain, report, tear down.
    """
    faulthandler.enable()    # a crash in the DDS layer leaves a Python stack on stderr
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignal()
    built = build_node(factory)
    if built is None:
        return 2
    freeze_start_up()
    try:
        serve_node(*built, stop, report_counts)
    except RetryElsewhere as err:
        built[0].get_logger().error(str(err))
        return EX_TEMPFAIL
    return 0


def node_main(cls: type[Node], report_counts: bool = True) -> Callable[[list[str] | None], int]:
    """A node executable's ``main`` (its console script's): :func:`run_node` of ``cls``. The function carries
    ``node_class`` and ``report_counts``, so that a graph_host builds what the executable would."""
    def main(args: list[str] | None = None) -> int:
        return run_node(cls, args, report_counts)
    main.node_class, main.report_counts = cls, report_counts
    return main


def build_node(factory: Callable[[], Node], context: rclpy.Context | None = None, own_context: bool = True) \
        -> tuple[Node, PublishCounts] | None:
    """The node, and the counts of every publisher it made; None on a :class:`ConfigError`, logged as one
    FATAL line naming the parameter, with the node's ``context`` (default: rclpy's) shut down if it is the
    node's own. One at a time in a process: the counting patches rclpy's Node while the node is built."""
    counts = PublishCounts()
    try:
        with counts.counting():
            node = factory()
    except ConfigError as err:
        rclpy.logging.get_logger(err.node).fatal(str(err))
        if own_context:
            rclpy.try_shutdown(context=context)
        return None
    counts.attach(node)
    return node, counts


def freeze_start_up() -> None:
    """Move everything made at start-up (numpy, scipy, python-control, the nodes) out of the collector's
    generations: a full collection would otherwise scan it, a pause of tens of ms in a lockstep hop."""
    gc.collect()
    gc.freeze()


def serve_node(node: Node, counts: PublishCounts, stop, report_counts: bool = True) -> None:
    """Spin ``node`` until ``stop.requested`` (a :class:`StopSignal`, or any object with that flag), then
    :func:`stop_node`. An exception of a callback propagates, after the same sequence."""
    try:
        LeanExecutor(node, stop).spin()
    except ExternalShutdownException:
        pass
    finally:
        stop_node(node, counts, report_counts)


def stop_node(node: Node, counts: PublishCounts, report_counts: bool = True,
              own_context: bool = True) -> None:
    """A node's stop sequence, once no executor serves it: a node with ``until_drained()`` keeps spinning
    until the predicate it returns is true (the recorder takes what is still coming); its counts are
    reported (and, with a recorder, confirmed held) unless ``report_counts`` is false; then, under the
    teardown watchdog, its ``on_teardown()`` runs, it is torn down and its context, if its own, shut down."""
    _finish(node, counts if report_counts else None)
    watchdog = _teardown_watchdog()
    closing = getattr(node, 'on_teardown', None)
    if closing:
        closing()
    context = node.context
    node.destroy_node()
    if own_context:
        rclpy.try_shutdown(context=context)
    watchdog.cancel()
    faulthandler.cancel_dump_traceback_later()


def _finish(node: Node, counts: PublishCounts | None) -> None:
    """What a node does between its stop and its teardown: drain, report (see :func:`run_node`)."""
    drained = getattr(node, 'until_drained', None)
    if drained is not None and node.context.ok():
        try:
            LeanExecutor(node).spin(drained())
        except ExternalShutdownException:
            pass
    if counts is not None and counts.node is not None and node.context.ok():
        counts.report(REPORT_WAIT_S)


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
