"""Publish a recorded run back onto its topics, as recorded (raw CDR), paced by the bag's receive times.

``/clock`` follows the bag: a recorded ``/clock`` topic is replayed like any other (it is the run's own
simulated time); a bag without one gets ``/clock`` published at each message's receive time, so nodes
with ``use_sim_time`` see the recorded time line. Each topic is offered the QoS it was recorded with
when all its publishers agreed (``rosio.ros_qos``). A topic whose message type is not installed here
(a bag from a robot with message packages of its own) is skipped and named in ``ReplayResult.skipped``.
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from dr_ugv_bag import MissingTopicError, open_bag, read_raw
from dr_ugv_bag.rosio import message_class, ros_qos

__all__ = ['ReplayResult', 'replay']


@dataclass(frozen=True)
class ReplayResult:
    messages: int
    per_topic: dict[str, int]
    duration_s: float          # of the bag's time line that was replayed
    skipped: tuple[str, ...]   # topics whose message type is not installed


def _wait_for_subscribers(publishers: list, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(p.get_subscription_count() for p in publishers):
            time.sleep(0.2)     # the subscribers' side of the match settles a little after ours
            return
        time.sleep(0.02)


def replay(path: str, rate: float = 1.0, topics: Sequence[str] | None = None, discovery_wait: float = 2.0,
           args: list[str] | None = None) -> ReplayResult:
    """Replay the bag at ``path`` at ``rate`` times its recorded pace (``inf``: as fast as possible).

    Before the first message it waits until every topic has a subscriber, at most ``discovery_wait`` (s)
    (topics nobody listens to are published all the same). Raises ``BagError``.
    """
    if not rate > 0:
        raise ValueError(f'--rate must be > 0, got {rate}')
    bag = open_bag(path)
    names = list(topics) if topics else sorted(bag.topics)
    missing = [n for n in names if n not in bag.topics]
    if missing:
        raise MissingTopicError(bag.path, f'no topic {missing[0]} in the bag')
    classes, skipped = {}, []
    for n in names:
        try:
            classes[n] = message_class(bag.topics[n].msgtype)
        except ValueError:
            skipped.append(n)
    names = [n for n in names if n in classes]
    raw = read_raw(bag, names)
    order = np.concatenate([np.full(len(raw[n]), i) for i, n in enumerate(names)]).astype(int)
    index = np.concatenate([np.arange(len(raw[n])) for n in names]).astype(int)
    stamps = np.concatenate([raw[n].log_time_ns for n in names]).astype(np.int64)
    sequence = np.argsort(stamps, kind='stable')
    rclpy.init(args=args)
    node = Node('bag_player')
    try:
        pubs = [node.create_publisher(classes[n], n, ros_qos(bag.topics[n].qos)) for n in names]
        clock = None if '/clock' in bag.topics else node.create_publisher(Clock, '/clock', 10)
        _wait_for_subscribers(pubs + ([clock] if clock else []), discovery_wait)
        start_wall, start_bag = time.monotonic(), int(stamps[sequence[0]]) if len(sequence) else 0
        last_clock = None
        for j in sequence:
            t_ns = int(stamps[j])
            if np.isfinite(rate):
                delay = start_wall + (t_ns - start_bag) / 1e9 / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            if clock is not None and t_ns != last_clock:
                clock.publish(Clock(clock=rclpy.time.Time(nanoseconds=t_ns).to_msg()))
                last_clock = t_ns
            pubs[order[j]].publish(bytes(raw[names[order[j]]].message(int(index[j]))))
        time.sleep(0.5)            # let reliable delivery finish before the participant goes away
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    duration = (int(stamps.max()) - int(stamps.min())) / 1e9 if len(stamps) else 0.0
    return ReplayResult(int(len(stamps)), {n: len(raw[n]) for n in names}, duration, tuple(skipped))
