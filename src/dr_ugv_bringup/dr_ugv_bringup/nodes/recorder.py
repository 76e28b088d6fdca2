"""Recorder node: every topic of a run, as received (raw CDR), into a rosbag2 bag on MCAP.

Parameters: ``output`` (bag folder, must not exist), ``topics`` (``name:pkg/msg/Type`` entries),
``durable_topics`` (the topics whose publishers are transient local), ``custom_data`` (``key=value``
entries, stored in metadata.yaml), ``flush_period`` (s, wall time), and for a graph that must not start
before the recorder listens: ``expect_publishers`` (``topic=count`` entries) and ``ready_node``, a node
name the recorder makes appear once every subscription has matched its expected publishers. Subscriptions
are reliable and keep-all, so the reader never drops what it has not taken; transient local for
``durable_topics``, so what was published before the recorder matched (a latched /path) is recorded too,
volatile otherwise (a transient-local reader would not match a volatile publisher). The offered QoS stored
for each topic is read from the graph when its first message arrives (or at close for a topic that stayed
silent). SIGINT or SIGTERM first drains what the DDS readers still hold, then closes the bag completely
(summary, footer, metadata.yaml); after a SIGKILL, ``dr-ugv bag salvage`` recovers every complete chunk.
"""
from __future__ import annotations

import sys

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from dr_ugv_bringup.bagio import BagWriter
from dr_ugv_bringup.rosio import bag_qos, message_class
from dr_ugv_control.nodes.common import StopSignal

RECORD_QOS = {durable: QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                                  durability=durability)
              for durable, durability in ((False, DurabilityPolicy.VOLATILE),
                                          (True, DurabilityPolicy.TRANSIENT_LOCAL))}
# On a stop signal, keep taking messages until none has arrived for this long (s).
DRAIN_QUIET = 0.3


class RecorderError(ValueError):
    """A parameter the recorder cannot use."""


def parse_topics(entries: list[str]) -> dict[str, str]:
    """``['/odom:nav_msgs/msg/Odometry', ...]`` -> {topic: type}, checking that each type imports."""
    topics = {}
    for entry in entries:
        name, _, msgtype = entry.partition(':')
        if not name.startswith('/') or msgtype.count('/') != 2:
            raise RecorderError(f"parameter 'topics': expected '/name:pkg/msg/Type', got {entry!r}")
        try:
            message_class(msgtype)
        except ValueError as exc:
            raise RecorderError(f"parameter 'topics': {exc}") from None
        topics[name] = msgtype
    if not topics:
        raise RecorderError("parameter 'topics': no topic to record")
    return topics


def parse_expected(entries: list[str], topics: dict[str, str]) -> dict[str, int]:
    expected = {}
    for entry in entries:
        name, sep, count = entry.partition('=')
        if not sep or name not in topics or not count.isdigit():
            raise RecorderError(f"parameter 'expect_publishers': expected 'topic=count' with a recorded "
                                f'topic, got {entry!r}')
        expected[name] = int(count)
    return expected


def parse_custom_data(entries: list[str]) -> dict[str, str]:
    data = {}
    for entry in entries:
        key, sep, value = entry.partition('=')
        if not sep or not key:
            raise RecorderError(f"parameter 'custom_data': expected 'key=value', got {entry!r}")
        data[key] = value
    return data


class Recorder(Node):
    def __init__(self):
        super().__init__('recorder')
        output = self.declare_parameter('output', '', ParameterDescriptor(
            description='bag folder to create (must not exist)', read_only=True)).value
        topic_entries = self.declare_parameter('topics', [''], ParameterDescriptor(
            description="topics to record, as '/name:pkg/msg/Type'", read_only=True)).value
        durable = self.declare_parameter('durable_topics', [''], ParameterDescriptor(
            description='topics whose publishers offer transient local durability', read_only=True)).value
        custom = self.declare_parameter('custom_data', [''], ParameterDescriptor(
            description="'key=value' entries stored in the bag's custom data", read_only=True)).value
        expect = self.declare_parameter('expect_publishers', [''], ParameterDescriptor(
            description="'topic=count': publishers each subscription must match before ready_node appears",
            read_only=True)).value
        self.ready_node = self.declare_parameter('ready_node', '', ParameterDescriptor(
            description='node name to create once the expected publishers are matched (empty: none)',
            read_only=True)).value
        flush_period = self.declare_parameter('flush_period', 1.0, ParameterDescriptor(
            description='wall-clock period (s) at which the chunk in progress reaches the file')).value
        if not output:
            raise RecorderError("parameter 'output': the bag folder is required")
        if not flush_period > 0:
            raise RecorderError(f"parameter 'flush_period': must be > 0 s, got {flush_period}")
        self.topics = parse_topics([e for e in topic_entries if e])
        try:
            self.bag = BagWriter(output, custom_data=parse_custom_data([e for e in custom if e]))
        except (OSError, ValueError) as exc:
            raise RecorderError(f"parameter 'output': {exc}") from None
        unknown = sorted(set(durable) - set(self.topics) - {''})
        if unknown:
            raise RecorderError(f"parameter 'durable_topics': {unknown[0]} is not in 'topics'")
        self._subs = [self.create_subscription(message_class(t), name, self._callback(name),
                                               RECORD_QOS[name in durable], raw=True)
                      for name, t in self.topics.items()]
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(flush_period, self.bag.flush, clock=steady)
        self.expected = parse_expected([e for e in expect if e], self.topics)
        self.marker = None
        self._polls = 0
        if self.ready_node:
            self._poll = self.create_timer(0.02, self._announce_when_matched, clock=steady)
        self.get_logger().info(f'recording {len(self.topics)} topics to {output}')

    def _announce_when_matched(self) -> None:
        subs = dict(zip(self.topics, self._subs, strict=True))
        missing = [f'{t} ({subs[t].get_publisher_count()}/{n})' for t, n in self.expected.items()
                   if subs[t].get_publisher_count() < n]
        self._polls += 1
        if not missing:
            self._poll.cancel()
            # not remapped by the command line's __node:= (that names the recorder itself)
            self.marker = rclpy.create_node(self.ready_node, use_global_arguments=False)
            self.get_logger().info(f'every expected publisher matched: {self.ready_node} is up')
        elif self._polls % 250 == 0:
            self.get_logger().warn(f'still waiting for publishers: {", ".join(missing)}')

    def _callback(self, name: str):
        def record(data: bytes) -> None:
            if name not in self._declared():
                self._declare(name)
            self.bag.write(name, self.get_clock().now().nanoseconds, data)
        return record

    def _declared(self) -> set[str]:
        return {t.name for t in self.bag.topics}

    def _declare(self, name: str) -> None:
        offers = [bag_qos(info.qos_profile) for info in self.get_publishers_info_by_topic(name)]
        self.bag.add_topic(name, self.topics[name], offers)

    def close(self) -> None:
        for name in self.topics.keys() - self._declared():
            self._declare(name)
        self.bag.close()
        self.get_logger().info(f'closed {self.bag.path}: {self.bag.message_count} messages')
        if self.marker is not None:
            self.marker.destroy_node()


def main(args: list[str] | None = None) -> int:
    # Our own signal handling: rclpy's would shut the context down before the readers are drained.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignal()
    try:
        node = Recorder()
    except RecorderError as exc:
        print(f'recorder: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        while not stop.requested:
            rclpy.spin_once(node, timeout_sec=0.1)
        before = -1
        while before != node.bag.message_count:
            before = node.bag.message_count
            rclpy.spin_once(node, timeout_sec=DRAIN_QUIET)
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
