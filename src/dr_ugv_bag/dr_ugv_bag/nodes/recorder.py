"""Recorder node: every topic of a run, as received (raw CDR), into a rosbag2 bag on MCAP.

Parameters: ``output`` (bag folder, must not exist; default ``bags/dr_ugv_<date-time>`` from the working
directory), ``topics`` (``name:pkg/msg/Type`` entries; default: every topic of the dr-ugv stack),
``durable_topics`` (the topics whose publishers are transient local), ``custom_data`` (``key=value``
entries, stored in metadata.yaml), ``flush_period`` (s, wall time), ``log_time`` (``receive``: the
recorder's clock, as rosbag2; ``stamp``: the message's own stamp, see dr_ugv_bag.stamps), and for a
graph that must not start before the recorder listens: ``expect_publishers`` (``topic=count`` entries) and
``ready_node``, a node name the recorder makes appear once every subscription has matched its expected
publishers. Subscriptions are reliable and keep-all, so the reader never drops what it has not taken;
transient local for ``durable_topics``, so what was published before the recorder matched (a latched
/path) is recorded too, volatile otherwise (a transient-local reader would not match a volatile publisher).
The offered QoS stored for each topic is read from the graph when its first message arrives (or at close
for a topic that stayed silent.

Run integrity (docs/architecture.md):
* ``period_topics`` (with ``period``, T in s, and ``first_period``): topics that carry one message per
  period. The recorder publishes on ``/recorder/progress`` (sensor_msgs/TimeReference, transient local)
  the stamp of the newest period k such that it holds every message of every period up to k on all of
  them; a lockstep simulator waits for it (its ``recorder_window``), and a runner waits for it before it
  stops the other nodes.
* ``expect_reports``: the nodes that report on /publish_counts (dr_ugv_ros.node.PublishCounts)
  when they stop. On SIGINT/SIGTERM the recorder keeps taking messages until every such node has reported
  (but the one a ``/run_outcome`` names as failed) and it holds as many messages of each topic as were
  published, at most ``close_timeout`` s; it stores the verdict in the custom data ``publish_check`` (``ok``
  or the differences), then closes the bag completely (summary, footer, metadata.yaml). While nodes report,
  it says on ``/recorder/held_reports`` whose reported messages it holds (a node waits for that before it
  exits, so nothing is lost with its writers). Without
  ``expect_reports`` it drains until nothing has arrived for 0.3 s. After a SIGKILL, ``dr-ugv bag salvage``
  recovers every complete chunk.
"""
from __future__ import annotations

import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import TimeReference

from dr_ugv_bag import BagWriter
from dr_ugv_bag.rosio import bag_qos, message_class, recorded_topics
from dr_ugv_bag.stamps import stamp_ns
from dr_ugv_bag.verify import count_mismatches, published_totals
from dr_ugv_base.limits import PERIOD_S
from dr_ugv_ros.endpoints import publisher
from dr_ugv_ros.interfaces import HELD_REPORTS, PERIOD_TOPICS, PROGRESS, PUBLISH_COUNTS, RUN_OUTCOME, resolved
from dr_ugv_ros.node import follow_no_clock, node_main
from dr_ugv_ros.params import Params
from dr_ugv_ros.periods import PeriodClock

RECORD_QOS = {durable: QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                                  durability=durability)
              for durable, durability in ((False, DurabilityPolicy.VOLATILE),
                                          (True, DurabilityPolicy.TRANSIENT_LOCAL))}
# On a stop signal without expected reports, keep taking messages until none has arrived for this long (s).
DRAIN_QUIET = 0.3
PROGRESS_POLL = 0.05    # s (steady): a progress that advanced by less than progress_every goes out then


def parse_topics(entries: list[str]) -> dict[str, str]:
    """``['/odom:nav_msgs/msg/Odometry', ...]`` -> {topic: type}, checking that each type imports; a
    ValueError says what is wrong."""
    topics = {}
    for entry in entries:
        name, _, msgtype = entry.partition(':')
        if not name.startswith('/') or msgtype.count('/') != 2:
            raise ValueError(f"expected '/name:pkg/msg/Type', got {entry!r}")
        message_class(msgtype)
        topics[name] = msgtype
    if not topics:
        raise ValueError('no topic to record')
    return topics


def parse_expected(entries: list[str], topics: dict[str, str]) -> dict[str, int]:
    expected = {}
    for entry in entries:
        name, sep, count = entry.partition('=')
        if not sep or name not in topics or not count.isdigit():
            raise ValueError(f"expected 'topic=count' with a recorded topic, got {entry!r}")
        expected[name] = int(count)
    return expected


def parse_custom_data(entries: list[str]) -> dict[str, str]:
    data = {}
    for entry in entries:
        key, sep, value = entry.partition('=')
        if not sep or not key:
            raise ValueError(f"expected 'key=value', got {entry!r}")
        data[key] = value
    return data


class PeriodProgress:
    """Which periods the recorder holds on each per-period topic; ``complete`` is the newest period k such
    that every topic has every period from ``first`` to k (-1 before that). Pure bookkeeping, no ROS."""

    def __init__(self, topics: list[str], first: int | None):
        self.first = first
        self.next = {t: first for t in topics}          # first period not yet held, per topic
        self.ahead: dict[str, set[int]] = {t: set() for t in topics}

    def add(self, topic: str, k: int) -> None:
        nxt = self.next[topic]
        if nxt is None:         # first message of a topic, when the first period is not given
            nxt = self.next[topic] = k
        if k == nxt:
            ahead = self.ahead[topic]
            nxt += 1
            while nxt in ahead:
                ahead.remove(nxt)
                nxt += 1
            self.next[topic] = nxt
        elif k > nxt:
            self.ahead[topic].add(k)

    @property
    def complete(self) -> int:
        if not self.next or any(n is None for n in self.next.values()):
            return -1
        return min(self.next.values()) - 1


class Recorder(Node):
    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)

        p = Params(self)
        output = p.string('output', '', 'bag folder to create (must not exist; default bags/dr_ugv_<time>)')
        topic_entries = p.strings('topics', "topics to record, as '/name:pkg/msg/Type' (default: the dr-ugv "
                                  "stack's, with its period_topics)")
        durable = p.strings('durable_topics', 'topics whose publishers offer transient local durability')
        custom = p.strings('custom_data', "'key=value' entries stored in the bag's custom data")
        expect = p.strings('expect_publishers', "'topic=count': publishers each subscription must match "
                           'before ready_node appears')
        self.ready_node = p.string('ready_node', '', 'node name to create once the expected publishers are '
                                   'matched (empty: none)')
        flush_period = p.double('flush_period', 1.0, 'wall-clock period (s) at which the chunk in progress '
                                'reaches the file', 0.0, 3600.0, low_open=True)
        self.log_time = p.string('log_time', 'receive', "a message's log time: the recorder's clock, or its "
                                 'own stamp (lockstep runs)', ('receive', 'stamp'))
        if self.log_time == 'stamp':
            follow_no_clock(self, 'log times are the stamps: the recorder reads no clock')
        period = p.double('period', 0.1, 'fast period T, s (the grid of period_topics)', *PERIOD_S)
        period_topics = p.strings('period_topics', 'topics with one message per period')
        first = p.integer('first_period', -1, "the first period of period_topics (-1: each topic's first)",
                          -1, 2**31 - 1)
        self.progress_every = p.integer('progress_every', 10, '/recorder/progress at least every this many '
                                        'periods (and within 50 ms of wall time)', 1, 1_000_000)
        self.expect_reports = p.strings('expect_reports', 'nodes that report their publish counts on '
                                        '/publish_counts when they stop')
        self.close_timeout = p.double('close_timeout', 10.0, 'at a stop, wait at most this long (s, wall) '
                                      'for the expected reports and their messages', 0.0, 3600.0)
        if not output:       # as `ros2 bag record`: a new folder named for the time, here under bags/
            output = time.strftime('bags/dr_ugv_%Y_%m_%d-%H_%M_%S')
        # the names are the stack's; under a namespace the topics are there (and so named in the bag)
        namespace = self.get_namespace()
        self.here = lambda name: resolved(name, namespace)
        durable, period_topics = self._topics(p, topic_entries, durable, period_topics, expect)
        if namespace != '/':
            custom.append(f'namespace={namespace}')
        self.grid = PeriodClock(period)
        self._open_bag(p, output, custom)
        self.progress = PeriodProgress(period_topics, first if first >= 0 else None)
        self.latest_ns = 0                       # newest stamp seen: the log time of a stamp-less message
        self.reports: dict[str, dict[str, int]] = {}    # node -> topic -> messages it published
        self.failed_node = ''                    # named by a /run_outcome 'aborted'
        self.last_arrival = time.monotonic()
        self.declared: set[str] = set()          # topics declared in the bag (at their first message)
        self.held: set[str] = set()             # reporting nodes whose reported messages are all here
        self.published_k = -1
        self.marker = None
        self._polls = 0
        self._endpoints(durable, flush_period)
        self.get_logger().info(f'recording {len(self.topics)} topics to {output}')

    def _endpoints(self, durable: list[str], flush_period: float) -> None:
        """A subscription per recorded topic, the progress and held-report publishers, the timers."""
        self._subs = [self.create_subscription(message_class(t), name, self._callback(name, t),
                                               RECORD_QOS[name in durable], raw=True)
                      for name, t in self.topics.items()]
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(flush_period, self.bag.flush, clock=steady)
        self.pub_progress = publisher(self, PROGRESS, TimeReference)
        self.pub_held = publisher(self, HELD_REPORTS, DiagnosticStatus)
        if self.progress.next:
            self.create_timer(PROGRESS_POLL, self._publish_progress, clock=steady)
        if self.ready_node:
            self._poll = self.create_timer(0.02, self._announce_when_matched, clock=steady)

    def _open_bag(self, p: Params, output: str, custom: list[str]) -> None:
        """The bag folder ``output`` with its custom data."""
        try:
            custom_data = parse_custom_data(custom)
        except ValueError as exc:
            raise p.error('custom_data', str(exc)) from None
        try:
            self.bag = BagWriter(output, custom_data=custom_data)
        except (OSError, ValueError) as exc:
            raise p.error('output', str(exc)) from None

    def _topics(self, p: Params, entries: list[str], durable: list[str], period_topics: list[str],
                expect: list[str]) -> tuple[list[str], list[str]]:
        """Check the topic parameters; set ``topics`` and ``expected`` (resolved under the namespace) and give
        the durable and period topics, resolved."""
        if not entries:     # the stack's topics, one message per period on most
            entries, durable = recorded_topics()
            period_topics = [t for t in PERIOD_TOPICS if t in {e.split(':')[0] for e in entries}]
        try:
            topics = parse_topics(entries)
        except ValueError as exc:
            raise p.error('topics', str(exc)) from None
        unknown = sorted((set(durable) | set(period_topics)) - set(topics))
        if unknown:
            raise p.error('durable_topics' if unknown[0] in durable else 'period_topics',
                          f"{unknown[0]} is not in 'topics'")
        try:
            expected = parse_expected(expect, topics)
        except ValueError as exc:
            raise p.error('expect_publishers', str(exc)) from None
        if PUBLISH_COUNTS not in topics and self.expect_reports:
            raise p.error('expect_reports', f"{PUBLISH_COUNTS} must be in 'topics'")
        self.topics = {self.here(n): t for n, t in topics.items()}
        self.expected = {self.here(n): count for n, count in expected.items()}
        return [self.here(n) for n in durable], [self.here(n) for n in period_topics]

    def _announce_when_matched(self) -> None:
        subs = dict(zip(self.topics, self._subs, strict=True))
        missing = [f'{t} ({subs[t].get_publisher_count()}/{n})' for t, n in self.expected.items()
                   if subs[t].get_publisher_count() < n]
        self._polls += 1
        if not missing:
            self._poll.cancel()
            # not remapped by the command line's __node:= (that names the recorder itself)
            self.marker = rclpy.create_node(self.ready_node, context=self.context, use_global_arguments=False)
            self.get_logger().info(f'every expected publisher matched: {self.ready_node} is up')
        elif self._polls % 250 == 0:
            self.get_logger().warn(f'still waiting for publishers: {", ".join(missing)}')

    def _callback(self, name: str, msgtype: str):
        by_period = name in self.progress.next
        stamped = self.log_time == 'stamp'
        report, outcome = name == self.here(PUBLISH_COUNTS), name == self.here(RUN_OUTCOME)

        def record(data: bytes) -> None:
            if name not in self.declared:
                self._declare(name)
            stamp = stamp_ns(msgtype, data)
            if stamp is not None:
                self.latest_ns = max(self.latest_ns, stamp)
                if by_period and (k := self.grid.index_ns(stamp)) is not None:
                    self.progress.add(name, k)
                    if self.progress.complete >= self.published_k + self.progress_every:
                        self._publish_progress()
            log = (stamp if stamp is not None else self.latest_ns) if stamped \
                else self.get_clock().now().nanoseconds
            self.bag.write(name, log, data, stamp if stamp is not None else log)
            self.last_arrival = time.monotonic()
            if report:
                self._take_report(data)
            if len(self.held) < len(self.reports):
                self._confirm_held()
            if outcome:
                said = deserialize_message(data, DiagnosticStatus)
                self.failed_node = next((v.value for v in said.values if v.key == 'node'), '')
        return record

    def _publish_progress(self) -> None:
        k = self.progress.complete
        if k > self.published_k:
            self.published_k = k
            stamp = self.grid.stamp(k)
            msg = TimeReference(time_ref=stamp, source='recorder')
            msg.header.stamp = stamp
            self.pub_progress.publish(msg)

    def _take_report(self, data: bytes) -> None:
        for status in deserialize_message(data, DiagnosticArray).status:
            try:
                self.reports[status.name] = {v.key: int(v.value) for v in status.values}
            except ValueError:
                self.get_logger().error(f'{PUBLISH_COUNTS}: a count of {status.name} is not an integer')

    def _confirm_held(self) -> None:
        """Say which reporting nodes' messages are all here: for every topic a node reported, the bag
        holds at least what the nodes reported so far published on it (a node that has not reported yet
        can only add to what is held, so a shortfall is never hidden; the close check is exact)."""
        published = published_totals(self.reports)
        recorded = {t.name: t.message_count for t in self.bag.topics}
        held = {node for node, counts in self.reports.items()
                if all(recorded.get(t, 0) >= published[t] for t in counts if t in self.topics)}
        if held - self.held:
            self.held |= held
            self.pub_held.publish(DiagnosticStatus(
                level=DiagnosticStatus.OK, name='recorder', hardware_id='dr_ugv', message='held',
                values=[KeyValue(key=n, value='held') for n in sorted(self.held)]))

    def _declare(self, name: str) -> None:
        offers = [bag_qos(info.qos_profile) for info in self.get_publishers_info_by_topic(name)]
        self.bag.add_topic(name, self.topics[name], offers)
        self.declared.add(name)

    def missing_reports(self, but_failed: bool = False) -> list[str]:
        """Expected nodes that have not reported their publish counts (``but_failed``: but a failed one)."""
        return [n for n in self.expect_reports if n not in self.reports
                and not (but_failed and n.rsplit('/', 1)[-1] == self.failed_node)]

    def mismatches(self) -> list[str]:
        """Topics whose recorded count differs from the sum of the reported published counts."""
        recorded = {t.name: t.message_count for t in self.bag.topics}
        return count_mismatches(self.reports, recorded, not self.missing_reports(), self.topics)

    def drained(self, deadline: float) -> bool:
        """At a stop: every expected report is in (but a failed node's) with all its messages, or the time
        is up; without expected reports, nothing has arrived for DRAIN_QUIET s."""
        now = time.monotonic()
        if now > deadline:
            return True
        if not self.expect_reports:
            return now - self.last_arrival > DRAIN_QUIET
        return not self.missing_reports(but_failed=True) and not self.mismatches()

    def until_drained(self):
        """At a stop (run_node): the predicate that ends the drain, within close_timeout from now."""
        deadline = time.monotonic() + self.close_timeout
        self.last_arrival = time.monotonic()
        return lambda: self.drained(deadline)

    def on_teardown(self) -> None:
        for name in self.topics.keys() - self.declared:
            self._declare(name)
        self._publish_progress()
        if self.expect_reports:
            problems = [f'no publish counts from {n}' for n in self.missing_reports()] + self.mismatches()
            self.bag.custom_data['publish_check'] = '; '.join(problems) or 'ok'
            for line in problems:
                self.get_logger().error(f'publish check: {line}')
        self.bag.close()
        self.get_logger().info(f'closed {self.bag.path}: {self.bag.message_count} messages')
        if self.marker is not None:
            self.marker.destroy_node()


# The recorder reports no publish counts of its own: what it publishes (progress, held reports) is not
# recorded, and it would wait for its own confirmation.
main = node_main(Recorder, report_counts=False)


if __name__ == '__main__':
    sys.exit(main())
