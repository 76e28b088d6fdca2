"""Between bags and rclpy: message classes from type names, QoS records in both directions."""
from __future__ import annotations

import functools
import importlib
from collections.abc import Sequence

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosReliability

from dr_ugv_bag import qos_profile
from dr_ugv_ros.interfaces import BY_NAME, TOPICS
from dr_ugv_ros.qos import PROFILES

__all__ = ['message_class', 'bag_qos', 'ros_qos', 'topic_types', 'recorded_topics']

# Depth used to replay a topic whose recorded offer says 0 (DDS does not report the depth).
REPLAY_DEPTH = 1000


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``pkg/msg/Type``; ValueError when it is not one.

    The name comes from files (a bag's metadata, a parameter): only a message package is ever imported,
    one the Jazzy type store knows or a ``*_msgs`` package, and only its ``msg`` module; the class must be
    a generated ROS message."""
    parts = msgtype.split('/')
    if len(parts) != 3 or parts[1] != 'msg' or not all(p.isidentifier() for p in parts):
        raise ValueError(f'not a message type name: {msgtype!r} (expected pkg/msg/Type)')
    pkg, kind, name = parts
    if pkg not in _message_packages() and not pkg.endswith('_msgs'):
        raise ValueError(f'{msgtype!r} is not in a message package (the Jazzy type store\'s or a *_msgs one)')
    try:
        cls = getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ImportError, AttributeError):
        raise ValueError(f'unknown message type {msgtype!r}') from None
    if not (isinstance(cls, type) and hasattr(cls, 'get_fields_and_field_types')):
        raise ValueError(f'{msgtype!r} is not a ROS message class')
    return cls


@functools.cache
def _message_packages() -> frozenset[str]:
    from rosbags.typesys import Stores, get_typestore
    return frozenset(t.split('/')[0] for t in get_typestore(Stores.ROS2_JAZZY).types)


def bag_qos(profile: QoSProfile) -> Qos:
    """rclpy's offered QoS as the bag's (rosbags) QoS record."""
    return qos_profile(
        max(int(profile.depth), 0),
        reliability='reliable' if profile.reliability == ReliabilityPolicy.RELIABLE else 'best_effort',
        durability=('transient_local' if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                    else 'volatile'),
        history='keep_all' if profile.history == HistoryPolicy.KEEP_ALL else 'keep_last')


def ros_qos(offers: Sequence[Qos]) -> QoSProfile:
    """The QoS to publish a recorded topic again: its offer when all publishers offered the same, else
    reliable and volatile (rosbag2's rule); a deep keep-last history so a burst is not overwritten."""
    durable = bool(offers) and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offers)
    reliable = not offers or all(q.reliability == QosReliability.RELIABLE for q in offers)
    keep_all = bool(offers) and all(q.history == QosHistory.KEEP_ALL for q in offers)
    depth = max([q.depth for q in offers] + [REPLAY_DEPTH])
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if durable else DurabilityPolicy.VOLATILE)


def topic_types() -> dict[str, tuple[type, QoSProfile]]:
    """Every topic of the interface table that this installation can carry: message class and the QoS its
    publisher offers."""
    table = {}
    for t in TOPICS:
        try:
            table[t.name] = (message_class(t.type), PROFILES[t.qos])
        except ValueError:
            continue
    return table


def recorded_topics() -> tuple[list[str], list[str]]:
    """``/name:pkg/msg/Type`` for every topic of the stack that this installation can carry, and the
    names of those whose publishers are transient local: the stack's own (a node outside it, Nav2 or
    teleop, publishes volatile, which a transient-local reader would not match)."""
    table = sorted((name, v) for name, v in topic_types().items() if BY_NAME[name].recorded)
    return ([f'{name}:{BY_NAME[name].type}' for name, _ in table],
            [name for name, (_, qos) in table if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
             and BY_NAME[name].from_stack])
