"""The stack's two QoS profiles, named for what they carry (the interface table says which topic has which).

Every topic is reliable. ``stream``: every message counts; keep last :data:`DEPTH`, which is how far back a
writer can resend a sample a reader missed on the transport (and what a late transient-local subscriber
gets). Not rclpy's qos_profile_sensor_data (best effort, keep last 5): no lockstep period may be lost.
Transient local because a subscriber's side of a match can complete before the publisher's: a volatile
writer then drops the first samples for a reader that had already matched it; a durable one resends them.
A best-effort or volatile subscriber still matches. ``latest``: only the newest message matters (the
path, reports, the run outcome), kept for a subscriber that matches late. docs/architecture.md, QoS.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .interfaces import BY_NAME

__all__ = ['DEPTH', 'STREAM_QOS', 'LATEST_QOS', 'PROFILES', 'qos_of']

DEPTH = 1000
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
PROFILES = {'stream': STREAM_QOS, 'latest': LATEST_QOS}


def qos_of(topic: str) -> QoSProfile:
    """The profile the interface table gives ``topic`` (absolute name)."""
    return PROFILES[BY_NAME[topic].qos]
