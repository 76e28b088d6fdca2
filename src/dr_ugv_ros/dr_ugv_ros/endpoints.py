"""A stack node's publishers and subscriptions from the interface table: name, type and QoS in one place.

Each endpoint uses the topic's relative name (so a namespace moves the whole stack), the table's type and
profile, and declares ROS 2's QoS override parameters (``qos_overrides.<topic>.publisher.reliability``, …,
rclpy's QoSOverridingOptions), so that a user changes a topic's QoS from a parameters file, without code.
"""
from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSPolicyKind
from rclpy.qos_overriding_options import QoSOverridingOptions

from .interfaces import BY_NAME, subscription_profile
from .qos import PROFILES

__all__ = ['OVERRIDABLE', 'message_class', 'publisher', 'subscription']

# The policies a parameters file may override on every endpoint of the stack
OVERRIDABLE = QoSOverridingOptions(policy_kinds=(QoSPolicyKind.RELIABILITY, QoSPolicyKind.DURABILITY,
                                                 QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH))


def message_class(msgtype: str) -> type:
    """The rclpy class of ``pkg/msg/Type`` (ImportError or AttributeError where it is not installed)."""
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def publisher(node: Node, name: str, msg_type: type | None = None):
    """``node``'s publisher of table topic ``name`` (absolute, as the table has it)."""
    t = BY_NAME[name]
    return node.create_publisher(msg_type or message_class(t.type), t.relative, PROFILES[t.qos],
                                 qos_overriding_options=OVERRIDABLE)


def subscription(node: Node, name: str, callback: Callable[[Any], None], msg_type: type | None = None):
    """``node``'s subscription to table topic ``name``, with the profile of its inlet
    (:func:`.interfaces.subscription_profile`)."""
    t = BY_NAME[name]
    return node.create_subscription(msg_type or message_class(t.type), t.relative, callback,
                                    PROFILES[subscription_profile(name)], qos_overriding_options=OVERRIDABLE)
