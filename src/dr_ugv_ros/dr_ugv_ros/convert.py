"""Message translation helpers (REP-103 conventions)."""
from __future__ import annotations

import math

__all__ = ['quaternion_to_yaw', 'yaw_to_quaternion']


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad) of a ROS quaternion (x, y, z, w): message translation, REP-103."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), ROS order, of a rotation by yaw (rad) about z."""
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)
