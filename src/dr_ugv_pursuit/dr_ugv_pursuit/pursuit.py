"""Pure pursuit for a differential-drive robot whose position is sampled every N control periods.

The planner of the paper (sec. 7.1): at constant linear speed v, aim an arc at a lookahead point on
the path and turn it into angular-speed references for the two wheels. It runs only when a
position sample arrives (every N*T, paper sec. 7.2); between samples the wheel controllers hold the
last references, so one ``update`` per sample is the whole interface.

Beyond the paper, the parts an H path needs (see docs/architecture.md and the Nav2 RPP notes):
a forward-only progress index searched in a bounded arc-length window, an arc-length lookahead
clamped at the next cusp and at the end, rotate-in-place with hysteresis at reversals, slow-down on
the remaining length to the next stop, a latched goal, and wheel limiting by one common factor.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from dr_ugv_base.limits import (
    PHYSICAL,
    check_fields,
    setting,
    wheel_radius_setting,
    wheel_separation_setting,
)
from dr_ugv_control.cmd_vel import limit_wheel_speeds, wheel_speeds

from .path import Polyline, Projection

__all__ = ['Mode', 'PurePursuit', 'PursuitCommand', 'PursuitParams', 'approach_speed', 'at_goal',
           'curvature', 'next_mode', 'rotation_rate', 'MODES']

def _positive(default: float, doc: str, unit: str, runtime: bool = True):
    """A positive setting (may be set while the planner runs, unless ``runtime`` is false)."""
    return setting(default, doc, PHYSICAL, unit, low_open=True, runtime=runtime)


@dataclass(frozen=True)
class PursuitParams:
    """Validated pure-pursuit parameters (SI units).

    Defaults fit the paper's robot. Its wheels reach at most 0.1276 * 11.1 = 1.42 rad/s in steady
    state (eq. 12, full battery, no dead zone), so ``wheel_speed_limit`` = 1.2 rad/s keeps ~15 % of
    the battery for the wheel PI to reject disturbances. With r = 0.035 m the robot can then do at
    most 0.042 m/s; ``desired_linear_vel`` = 0.03 m/s needs 0.86 rad/s per wheel when straight, which
    leaves room for turns down to a radius of 0.19 m before the common factor slows the robot. At that
    speed the robot moves 9 mm per sensor period (N = 3, T = 0.1 s), far less than ``lookahead_dist`` =
    0.15 m, so the carrot moves smoothly between samples. ``rotate_to_heading_angular_vel`` = 0.4 rad/s
    turns the wheels at the same 0.86 rad/s; ``rotate_gain`` * N*T = 0.3 < 1, so a sampled turn does not
    overshoot.

    Each field's meaning, unit and range are on the field. All but the robot's geometry may change while
    the planner runs (node parameters, from the next position sample on). Where Nav2's Regulated Pure
    Pursuit has a parameter of the same meaning, the field (the node parameter, the scenario key) has its
    name.
    """

    lookahead_dist: float = _positive(0.15, 'arc length from the progress point to the carrot', 'm')
    desired_linear_vel: float = _positive(0.03, 'nominal linear speed v', 'm/s')
    wheel_radius: float = wheel_radius_setting()
    wheel_separation: float = wheel_separation_setting()
    wheel_speed_limit: float = _positive(
        1.2, 'largest wheel speed reference (both wheels scaled by one factor)', 'rad/s')
    search_window: float = _positive(0.3, 'arc length ahead searched for the closest point', 'm')
    cusp_tolerance: float = _positive(0.03, 'distance at which a reversal counts as reached', 'm')
    goal_tolerance: float = _positive(
        0.02, 'distance (and remaining length) at which the goal is reached', 'm')
    approach_velocity_scaling_dist: float = _positive(
        0.10, 'length to the next stop below which v is scaled down', 'm')
    min_approach_linear_velocity: float = _positive(0.01, 'floor of the approach speed', 'm/s')
    rotate_enter_angle: float = _positive(1.0, 'carrot bearing above which the robot rotates in place', 'rad')
    rotate_exit_angle: float = _positive(0.15, 'bearing below which rotation in place ends', 'rad')
    rotate_to_heading_angular_vel: float = _positive(0.4, 'largest angular speed rotating in place', 'rad/s')
    rotate_gain: float = _positive(1.0, 'proportional gain on the bearing while rotating', '1/s')

    def __post_init__(self):
        check_fields(self)
        if self.min_approach_linear_velocity > self.desired_linear_vel:
            raise ValueError(f'min_approach_linear_velocity must be <= desired_linear_vel '
                             f'({self.desired_linear_vel} m/s), got {self.min_approach_linear_velocity!r}')
        if self.desired_linear_vel / self.wheel_radius > self.wheel_speed_limit:
            raise ValueError(f'desired_linear_vel must be <= wheel_speed_limit * wheel_radius = '
                             f'{self.wheel_speed_limit * self.wheel_radius:.4g} m/s, '
                             f'got {self.desired_linear_vel!r}')
        if self.rotate_enter_angle > math.pi:
            raise ValueError(f'rotate_enter_angle must be <= pi rad, got {self.rotate_enter_angle!r}')
        if self.rotate_exit_angle >= self.rotate_enter_angle:
            raise ValueError(f'rotate_exit_angle must be < rotate_enter_angle ({self.rotate_enter_angle} '
                             f'rad), got {self.rotate_exit_angle!r}')


class Mode(enum.Enum):
    TRACK = 'track'
    ROTATE = 'rotate'
    GOAL = 'goal'


# The modes by index, as the rules on arrays (next_mode) carry them.
MODES = (Mode.TRACK, Mode.ROTATE, Mode.GOAL)
TRACK, ROTATE, GOAL = range(3)


@dataclass(frozen=True)
class PursuitCommand:
    """One planner output, for one position sample.

    wheel_left, wheel_right: wheel angular-speed references (rad/s), after the common-factor limit.
    v, omega: the limited body command (m/s, rad/s, omega > 0 counter-clockwise).
    lookahead_point: carrot (x, y) in the path frame (m).
    cross_track_error: signed distance to the path (m), positive when the robot is left of it.
    heading_error: path heading minus robot yaw (rad, wrapped to [-pi, pi)), positive = turn left.
    progress: forward-only arc length s (m) of the progress point; segment: its segment index.
    remaining_length: path length minus progress (m).
    """

    wheel_left: float
    wheel_right: float
    v: float
    omega: float
    lookahead_point: tuple[float, float]
    cross_track_error: float
    heading_error: float
    progress: float
    segment: int
    remaining_length: float
    mode: Mode

    @property
    def goal_reached(self) -> bool:
        return self.mode is Mode.GOAL


# The rules below work on scalars and on arrays of runs alike (the batched runner's): one definition.
def curvature(x_c, y_c):
    """Pure-pursuit curvature (1/m) of the arc from the robot to a carrot at (x_c, y_c) in base_link.

    kappa = 2 y_c / (x_c^2 + y_c^2): the circle tangent to the heading through the carrot.
    """
    d2 = x_c * x_c + y_c * y_c
    return np.where(d2 > 0.0, 2.0 * y_c / np.where(d2 > 0.0, d2, 1.0), 0.0)[()]


def approach_speed(speed, distance, approach_distance, min_speed):
    """Linear speed (m/s) at ``distance`` (m) of path left to the next stop.

    speed * distance / approach_distance inside approach_distance, floored at min_speed (Nav2 RPP
    ``approachVelocityConstraint``, driven by path length, not by the lookahead: PR #3047).
    """
    return np.maximum(min_speed, speed * np.minimum(1.0, distance / approach_distance))


def at_goal(remaining, last_stop, distance_to_end, end_ahead, tolerance):
    """The goal is reached: the remaining length (m) to the end, the last stop (``last_stop``), is within
    ``tolerance`` and so is the distance to the end, or the end is no longer ahead (``end_ahead`` <= 0, m
    along the heading: an overshoot)."""
    return np.logical_and(np.logical_and(remaining <= tolerance, last_stop),
                          np.logical_or(distance_to_end <= tolerance, end_ahead <= 0.0))


def next_mode(mode, turn, alpha, reached, params: PursuitParams):
    """The mode (an index of :data:`MODES`) and turn direction (+1: left) after a sample whose carrot is
    at bearing ``alpha`` (rad), ``reached``: :func:`at_goal` (see :class:`PurePursuit` for the rules)."""
    side = np.where(alpha >= 0.0, 1.0, -1.0)
    mode = np.where(reached, GOAL, mode)
    enter = np.logical_and(mode == TRACK, np.abs(alpha) > params.rotate_enter_angle)
    leave = np.logical_and(mode == ROTATE, np.abs(alpha) < params.rotate_exit_angle)
    turn = np.where(enter, side, turn)
    mode = np.where(enter, ROTATE, np.where(leave, TRACK, mode))
    turn = np.where(np.logical_and(mode == ROTATE, np.abs(alpha) <= 0.5 * math.pi), side, turn)
    return mode[()], turn[()]


def rotation_rate(turn, alpha, max_rate, gain):
    """Angular speed (rad/s) rotating in place toward the carrot at bearing ``alpha`` (rad), in the
    direction ``turn`` (+1: left): proportional to the bearing, capped at ``max_rate``."""
    return turn * np.minimum(max_rate, gain * np.abs(alpha))


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class PurePursuit:
    """Stateful pure-pursuit tracker of one path.

    State: the progress arc length s (forward-only), the next cusp not yet reached, the mode and,
    while rotating, the turn direction. Call ``update`` once per position sample; hold its wheel
    references until the next sample.

    - Progress: the closest point is searched in [s, min(s + search_window, next stop)], where the
      next stop is the next unreached cusp or the end. The first sample searches from 0 to the first
      stop. So s never decreases and never passes a reversal before the robot reaches it, which is
      what keeps it off the antiparallel, overlapping leg of a retraced path.
    - A cusp counts as reached when the robot is within ``cusp_tolerance`` of it; s then jumps to the
      cusp and the path up to the following stop opens.
    - Carrot: the point at arc length min(s + lookahead, next stop), interpolated on its segment.
    - Track mode: v from ``approach_speed`` on the length to the next stop; omega = v * kappa.
    - Rotate mode (v = 0) is entered when the carrot bearing |alpha| > rotate_enter_angle and left
      when |alpha| < rotate_exit_angle. While the carrot is behind (|alpha| > pi/2) the direction
      chosen on entry is kept, so a carrot straight behind (alpha near +-pi) cannot flip it.
    - Goal: once the remaining length and the distance to the end are both within goal_tolerance, or
      the remaining length is and the end is no longer ahead (overshoot), the mode latches to GOAL and
      every later command is zero. Both conditions are needed because a path may end where it starts.
    """

    def __init__(self, path: Polyline, params: PursuitParams | None = None):
        self.path = path
        self.params = PursuitParams() if params is None else params
        self._cusps = path.cusps()
        self.reset()

    def reset(self) -> None:
        """Start over at the beginning of the path."""
        self._s: float | None = None
        self._next_cusp = 0
        self._mode = Mode.TRACK
        self._turn = 1.0

    @property
    def progress(self) -> float:
        """Forward-only progress arc length (m); 0 before the first sample."""
        return 0.0 if self._s is None else self._s

    @property
    def mode(self) -> Mode:
        return self._mode

    def _stop(self) -> float:
        """Arc length (m) of the next stop: the next unreached cusp, else the end."""
        if self._next_cusp < len(self._cusps):
            return float(self._cusps[self._next_cusp])
        return self.path.length

    def _advance(self, p: np.ndarray) -> Projection:
        """Move the progress point for position p (m); open the path past a cusp once it is reached."""
        p_ = self.params
        while True:
            lo = 0.0 if self._s is None else self._s
            hi = self._stop() if self._s is None else min(self._s + p_.search_window, self._stop())
            proj = self.path.project(p, lo, hi)
            self._s = proj.s
            at_cusp = self._next_cusp < len(self._cusps) and \
                np.hypot(*(p - self.path.point_at(self._stop()))) <= p_.cusp_tolerance
            if not at_cusp:
                return proj
            self._s = self._stop()
            self._next_cusp += 1

    def update(self, x: float, y: float, yaw: float) -> PursuitCommand:
        """Plan for the pose (x, y) (m, path frame) and yaw (rad) sampled now."""
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise ValueError(f'pose must be finite, got ({x!r}, {y!r}, {yaw!r})')
        p_ = self.params
        p = np.array([x, y], dtype=float)
        proj = self._advance(p)
        s = self._s
        stop = self._stop()
        carrot = self.path.point_at(min(s + p_.lookahead_dist, stop))
        c, sn = math.cos(yaw), math.sin(yaw)
        dx, dy = carrot - p
        x_c, y_c = c * dx + sn * dy, -sn * dx + c * dy
        alpha = math.atan2(y_c, x_c)
        remaining = self.path.length - s

        ex, ey = self.path.points[-1] - p
        at_end = at_goal(remaining, stop == self.path.length, math.hypot(ex, ey), c * ex + sn * ey,
                         p_.goal_tolerance)
        code, turn = next_mode(MODES.index(self._mode), self._turn, alpha, at_end, p_)
        self._mode, self._turn = MODES[int(code)], float(turn)

        if self._mode is Mode.GOAL:
            v = omega = 0.0
        elif self._mode is Mode.ROTATE:
            v, omega = 0.0, rotation_rate(self._turn, alpha, p_.rotate_to_heading_angular_vel, p_.rotate_gain)
        else:
            v = approach_speed(p_.desired_linear_vel, stop - s, p_.approach_velocity_scaling_dist,
                               p_.min_approach_linear_velocity)
            omega = v * curvature(x_c, y_c)
        w_l, w_r = wheel_speeds(v, omega, p_.wheel_radius, p_.wheel_separation)
        w_l, w_r, factor = limit_wheel_speeds(w_l, w_r, p_.wheel_speed_limit)
        return PursuitCommand(
            wheel_left=w_l, wheel_right=w_r, v=v * factor, omega=omega * factor,
            lookahead_point=(float(carrot[0]), float(carrot[1])),
            cross_track_error=proj.cross_track, heading_error=_wrap(self.path.heading(proj.segment) - yaw),
            progress=s, segment=proj.segment, remaining_length=remaining, mode=self._mode)
