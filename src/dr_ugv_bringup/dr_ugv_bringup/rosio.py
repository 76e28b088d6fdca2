"""Between bags and rclpy: message classes from type names, QoS records in both directions."""
from __future__ import annotations

import importlib
from collections.abc import Sequence

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosReliability

from .bagio import qos_profile

__all__ = ['message_class', 'bag_qos', 'ros_qos']

# Depth used to replay a topic whose recorded offer says 0 (DDS does not report the depth).
REPLAY_DEPTH = 1000


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``pkg/msg/Type``; ValueError when it does not import."""
    parts = msgtype.split('/')
    if len(parts) != 3:
        raise ValueError(f'not a message type name: {msgtype!r} (expected pkg/msg/Type)')
    pkg, kind, name = parts
    try:
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ImportError, AttributeError):
        raise ValueError(f'unknown message type {msgtype!r}') from None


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
