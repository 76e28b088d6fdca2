"""The stack's QoS profiles as rclpy objects, made from the interface table's plain-data :data:`POLICIES`.

Every topic is reliable. ``stream``: every message counts; keep last :data:`DEPTH`, which is how far back a
writer can resend a sample a reader missed on the transport (and what a late transient-local subscriber
gets). ``latest``: only the newest message matters (the path, reports, the run outcome), kept for a
subscriber that matches late. Either offer matches any subscriber (reliable or best effort, volatile or
transient local). Subscriptions on inputs from outside the stack request ``sensor`` or ``command``
(:func:`.interfaces.subscription_profile`); docs/architecture.md, QoS.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .interfaces import BY_NAME, DEPTH, POLICIES

__all__ = ['DEPTH', 'STREAM_QOS', 'LATEST_QOS', 'PROFILES', 'profile', 'qos_of']


def profile(policies: dict) -> QoSProfile:
    """The rclpy profile of one :data:`POLICIES` entry."""
    return QoSProfile(history=HistoryPolicy[policies['history'].upper()], depth=policies['depth'],
                      reliability=ReliabilityPolicy[policies['reliability'].upper()],
                      durability=DurabilityPolicy[policies['durability'].upper()])


PROFILES = {name: profile(policies) for name, policies in POLICIES.items()}
STREAM_QOS, LATEST_QOS = PROFILES['stream'], PROFILES['latest']


def qos_of(topic: str) -> QoSProfile:
    """The profile the interface table gives ``topic``'s publishers (absolute name)."""
    return PROFILES[BY_NAME[topic].qos]
