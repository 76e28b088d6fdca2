"""A stack node's publishers and subscriptions from the interface table: name, type and QoS in one place.

Each endpoint uses the topic's relative name (so a namespace moves the whole stack), the table's type and
profile, and declares ROS 2's QoS override parameters (``qos_overrides.<topic>.publisher.reliability``, …,
rclpy's QoSOverridingOptions), so that a user changes a topic's QoS from a parameters file, without code.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSPolicyKind
from rclpy.qos_overriding_options import QoSOverridingOptions

from .interfaces import BY_NAME, subscription_profile
from .qos import PROFILES

__all__ = ['OVERRIDABLE', 'publisher', 'subscription']

# The policies a parameters file may override on every endpoint of the stack
OVERRIDABLE = QoSOverridingOptions(policy_kinds=(QoSPolicyKind.RELIABILITY, QoSPolicyKind.DURABILITY,
                                                 QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH))


def publisher(node: Node, name: str, msg_type: type):
    """``node``'s publisher of table topic ``name`` (absolute, as the table has it; the DDS tests check that
    each node offers the table's type)."""
    return node.create_publisher(msg_type, BY_NAME[name].relative, PROFILES[BY_NAME[name].qos],
                                 qos_overriding_options=OVERRIDABLE)


def subscription(node: Node, name: str, msg_type: type, callback: Callable[[Any], None]):
    """``node``'s subscription to table topic ``name``, with the profile of its inlet
    (:func:`.interfaces.subscription_profile`)."""
    return node.create_subscription(msg_type, BY_NAME[name].relative, callback,
                                    PROFILES[subscription_profile(name)], qos_overriding_options=OVERRIDABLE)
