"""Wheel odometry as ros2_controllers' diff_drive_controller computes it (jazzy, src/odometry.cpp), and its
correction by the slow position sensor.

Per update, from the wheels' angles (``position_feedback``, the controller's default) or speeds: each
wheel's travel over the update (angle increment times radius, or speed times radius times dt), then
linear = (left + right) / 2 and angular = (right - left) / separation, integrated exactly on the arc
(``integrateExact``), by 2nd-order Runge-Kutta when |angular| < 1e-6 rad; the twist is the rolling mean of
linear / dt and angular / dt over the last ``velocity_rolling_window_size`` updates. An update less than
0.1 ms after the previous one is skipped, as there. The first update only takes the wheels' angles (the
controller starts its old positions at 0, which on a robot whose encoders do not start at 0 would be a
jump; here the first angles are the origin).

Correction: a position sample (the slow sensor's pose, stamped) replaces the pose; the wheel odometry
integrates on from it. So between samples the pose is dead reckoning from the last sample, and its error
is the drift of at most N T of wheel travel. No ROS.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

__all__ = ['OdometryParams', 'WheelOdometry', 'MIN_DT', 'STRAIGHT']

MIN_DT = 1e-4       # s: diff_drive_controller's smallest interval it integrates over
STRAIGHT = 1e-6     # rad: below this heading change per update, Runge-Kutta 2 instead of the exact arc


@dataclass(frozen=True)
class OdometryParams:
    """diff_drive_controller's names: wheel_separation and wheel_radius (m), their multipliers,
    velocity_rolling_window_size, position_feedback (true: from the wheels' angles; false: speeds)."""

    wheel_separation: float = 0.15
    wheel_radius: float = 0.035
    wheel_separation_multiplier: float = 1.0
    left_wheel_radius_multiplier: float = 1.0
    right_wheel_radius_multiplier: float = 1.0
    velocity_rolling_window_size: int = 10
    position_feedback: bool = True

    def __post_init__(self):
        for name in ('wheel_separation', 'wheel_radius', 'wheel_separation_multiplier',
                     'left_wheel_radius_multiplier', 'right_wheel_radius_multiplier'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be finite and > 0, got {value!r}')
        if isinstance(self.velocity_rolling_window_size, bool) or self.velocity_rolling_window_size < 1:
            raise ValueError('velocity_rolling_window_size must be an integer >= 1, got '
                             f'{self.velocity_rolling_window_size!r}')


class WheelOdometry:
    """The pose (x, y, heading) in ``odom`` and the twist (linear, angular) of a differential drive."""

    def __init__(self, params: OdometryParams, x: float = 0.0, y: float = 0.0, heading: float = 0.0):
        self.params = params
        self.x, self.y, self.heading = float(x), float(y), float(heading)
        self.linear = self.angular = 0.0
        self.time: float | None = None
        self._old: tuple[float, float] | None = None       # the wheels' travel (m) at the last update
        self._linear = deque(maxlen=params.velocity_rolling_window_size)
        self._angular = deque(maxlen=params.velocity_rolling_window_size)

    @property
    def radii(self) -> tuple[float, float]:
        p = self.params
        return (p.wheel_radius * p.left_wheel_radius_multiplier,
                p.wheel_radius * p.right_wheel_radius_multiplier)

    def update(self, left: float, right: float, time: float) -> bool:
        """One update at ``time`` (s) from the wheels' angles (rad) or, without position feedback, their
        speeds (rad/s); False when it was not integrated (the first one, or too soon after the last)."""
        r_l, r_r = self.radii
        if self.time is None:
            self.time = time
            if self.params.position_feedback:
                self._old = (left * r_l, right * r_r)
            return False
        dt = time - self.time
        if dt < MIN_DT:
            return False
        if self.params.position_feedback:
            cur = (left * r_l, right * r_r)
            d_left, d_right = cur[0] - self._old[0], cur[1] - self._old[1]
            self._old = cur
        else:
            d_left, d_right = left * r_l * dt, right * r_r * dt
        linear = (d_left + d_right) * 0.5
        separation = self.params.wheel_separation * self.params.wheel_separation_multiplier
        angular = (d_right - d_left) / separation
        self._integrate(linear, angular)
        self.time = time
        self._linear.append(linear / dt)
        self._angular.append(angular / dt)
        self.linear = sum(self._linear) / len(self._linear)
        self.angular = sum(self._angular) / len(self._angular)
        return True

    def _integrate(self, linear: float, angular: float) -> None:
        """integrateExact: the arc of ``linear`` (m) turning ``angular`` (rad); RK2 when nearly straight."""
        if abs(angular) < STRAIGHT:
            direction = self.heading + angular * 0.5
            self.x += linear * math.cos(direction)
            self.y += linear * math.sin(direction)
            self.heading += angular
            return
        old, r = self.heading, linear / angular
        self.heading += angular
        self.x += r * (math.sin(self.heading) - math.sin(old))
        self.y += -r * (math.cos(self.heading) - math.cos(old))

    def correct(self, x: float, y: float, heading: float) -> None:
        """A position sample: the pose becomes the sample's; the wheels' angles and the twist stay."""
        self.x, self.y, self.heading = float(x), float(y), float(heading)
