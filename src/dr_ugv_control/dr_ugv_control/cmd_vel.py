"""A velocity front end for the dual-rate wheel loops: a body twist (v, omega) from any planner becomes the
two wheel-speed references, stamped on the fast grid, and a command that stops coming stops the wheels.

The conventions are ros2_control's diff_drive_controller's: ``wheel_separation``, ``wheel_radius``,
``cmd_vel_timeout`` (s; after it without a command the references are zero). No ROS import: the
``cmd_vel_bridge`` node only turns messages into :meth:`CmdVelFrontEnd.command` and :meth:`~.expire` calls.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dr_ugv_base.limits import PHYSICAL, check_fields, setting, wheel_radius_setting, wheel_separation_setting

__all__ = ['CmdVelParams', 'CmdVelFrontEnd', 'WheelReference', 'wheel_speeds', 'limit_wheel_speeds']


def wheel_speeds(v: float, omega: float, wheel_radius: float, wheel_separation: float) -> tuple[float, float]:
    """Diff-drive inverse kinematics: wheel angular speeds (rad/s), left and right.

    w_l = (v - omega*b/2) / r,  w_r = (v + omega*b/2) / r; positive drives the robot forward.
    """
    half = 0.5 * omega * wheel_separation
    return (v - half) / wheel_radius, (v + half) / wheel_radius


def limit_wheel_speeds(w_left, w_right, limit):
    """Scale both wheels by one factor so that neither exceeds ``limit`` (rad/s); scalars or arrays.

    Clipping each wheel on its own would change the ratio w_r/w_l, i.e. the curvature of the arc
    (ros2_controllers #470); a common factor keeps it. Returns (w_left, w_right, factor <= 1).
    """
    peak = np.maximum(np.abs(w_left), np.abs(w_right))
    factor = np.where(peak <= limit, 1.0, limit / np.where(peak > 0, peak, 1.0))[()]
    return w_left * factor, w_right * factor, factor


@dataclass(frozen=True)
class CmdVelParams:
    """The front end's settings (SI units); the timeout and the limit may change while it runs."""

    wheel_radius: float = wheel_radius_setting()
    wheel_separation: float = wheel_separation_setting()
    cmd_vel_timeout: float = setting(0.5, 'no command for this long stops the wheels (0: never)', PHYSICAL,
                                     's', runtime=True)
    wheel_speed_limit: float = setting(1.2, 'largest wheel speed reference (both wheels scaled by one '
                                       'factor)', PHYSICAL, 'rad/s', low_open=True, runtime=True)

    def __post_init__(self):
        check_fields(self)


@dataclass(frozen=True)
class WheelReference:
    """References for period k (stamped t_k = k T), rad/s."""

    k: int
    left: float
    right: float


class CmdVelFrontEnd:
    """Twists to wheel-speed references on the grid of period T.

    A command stamped t goes to the first period at or after t (the first the wheel loops can still
    use); commands must be finite. :meth:`expire` at time ``now`` returns the zero references once, when
    the newest command is older than ``cmd_vel_timeout``.
    """

    def __init__(self, params: CmdVelParams, period: float):
        self.params, self.period = params, period
        self.last_command: float | None = None      # s, the newest command's stamp
        self.stopped = True

    def _k(self, t: float) -> int:
        return math.ceil(t / self.period - 1e-9)

    def command(self, t: float, v: float, omega: float) -> WheelReference:
        """The references of the twist (v m/s, omega rad/s) stamped t (s); ValueError if not finite."""
        if not all(math.isfinite(x) for x in (t, v, omega)):
            raise ValueError(f'a command must be finite, got t = {t}, v = {v}, omega = {omega}')
        p = self.params
        left, right, _ = limit_wheel_speeds(*wheel_speeds(v, omega, p.wheel_radius, p.wheel_separation),
                                            p.wheel_speed_limit)
        self.last_command = t if self.last_command is None else max(self.last_command, t)
        self.stopped = False
        return WheelReference(self._k(t), left, right)

    def expire(self, now: float) -> WheelReference | None:
        """Zero references at ``now`` (s) if the newest command has timed out and the wheels still run."""
        timeout = self.params.cmd_vel_timeout
        if self.stopped or self.last_command is None or timeout <= 0 or now - self.last_command <= timeout:
            return None
        return self.halt(now)

    def halt(self, now: float) -> WheelReference:
        """Zero references at ``now`` (s), at once (a stop from outside: the bridge deactivated)."""
        self.stopped = True
        return WheelReference(self._k(now), 0.0, 0.0)
