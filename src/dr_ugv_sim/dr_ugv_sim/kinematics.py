"""Differential-drive (unicycle) kinematics and its exact integration over one fast period.

Frames per REP-103: x forward, y left, yaw counter-clockwise (rad) in ``odom``; yaw is kept continuous
(not wrapped). Wheel speeds w_l, w_r (rad/s, positive drives forward), radius r (m), separation b (m):

    v = r (w_r + w_l) / 2,  omega = r (w_r - w_l) / b.

Two integrators:

* :func:`integrate_twist` -- constant (v, omega) over the period: the exact arc, written with
  sinc(omega dt / 2) so the straight-line limit omega -> 0 loses no precision.
* :func:`integrate_wheels` -- wheel speeds that vary inside the period, as the first-order servos' do
  (:class:`dr_ugv_sim.servo.ServoSegment`). The heading is exact (r/b times the difference of the exact
  wheel-angle increments); the position, integral of v(t) (cos, sin)(yaw(t)), has no closed form and is
  integrated by composite 4-point Gauss-Legendre quadrature on ``substeps`` equal sub-steps (error O(h^8)).

The simulator uses :func:`integrate_wheels`: within T = 0.1 s a wheel covers 1 - exp(-T/tau) = 55 % of its
way to the new steady state, so taking (v, omega) constant would bias the path at every command change.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from dr_ugv_base.limits import check_fields, wheel_radius_setting, wheel_separation_setting

__all__ = ['Pose2D', 'DiffDriveGeometry', 'WheelTrajectory', 'integrate_twist', 'integrate_wheels',
           'advance_pose', 'quadrature', 'SUBSTEPS']

# Gauss-Legendre nodes and weights on [-1, 1], 4 points (exact for polynomials of degree 7).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)
SUBSTEPS = 4        # sub-steps of a period: exact to rounding for T = 0.1 s and the eq. 12 servo (tests)


def quadrature(dt: float, substeps: int = SUBSTEPS) -> tuple[np.ndarray, np.ndarray]:
    """The nodes t (s, in [0, dt], in order) and weights of the composite 4-point Gauss-Legendre rule on
    ``substeps`` sub-steps, 4 * substeps of each: the integral of f over [0, dt] is sum(w * f(t))."""
    h = dt / substeps
    t = (np.arange(substeps)[:, None] + (_GL_X[None, :] + 1) / 2) * h
    return t.ravel(), np.tile(_GL_W * h / 2, substeps)


@dataclass(frozen=True)
class Pose2D:
    """Planar pose in ``odom``: x, y (m), yaw (rad, CCW from x)."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def __post_init__(self):
        for name in ('x', 'y', 'yaw'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'pose {name} must be finite, got {getattr(self, name)!r}')


@dataclass(frozen=True)
class DiffDriveGeometry:
    """wheel_radius r (m) and wheel_separation b (m, between the wheel contact points); the settings and
    their assumed defaults are the planner's and the velocity front end's (``dr_ugv_base.limits``)."""

    wheel_radius: float = wheel_radius_setting()
    wheel_separation: float = wheel_separation_setting()

    def __post_init__(self):
        check_fields(self)

    def twist(self, w_left: float, w_right: float) -> tuple[float, float]:
        """Body twist (v m/s, omega rad/s) of the wheel speeds (rad/s)."""
        r, b = self.wheel_radius, self.wheel_separation
        return r * (w_right + w_left) / 2, r * (w_right - w_left) / b


class WheelTrajectory(Protocol):
    """A wheel's speed over a period, t in [0, dt] (s): w(t) (rad/s) and its integral (rad), vectorized."""

    def speed(self, t: np.ndarray) -> np.ndarray: ...

    def integral(self, t: np.ndarray) -> np.ndarray: ...


def _sinc(x: float) -> float:
    """sin(x)/x. Accurate to rounding near 0 too (sin(x) = x (1 - x^2/6 ...) has no cancellation)."""
    return math.sin(x) / x if x != 0.0 else 1.0


def integrate_twist(pose: Pose2D, v: float, omega: float, dt: float) -> Pose2D:
    """Exact pose after dt (s) at constant v (m/s), omega (rad/s): the arc of radius v/omega.

    chord = v dt sinc(omega dt / 2), along the mean heading yaw + omega dt / 2.
    """
    half = omega * dt / 2
    chord = v * dt * _sinc(half)
    heading = pose.yaw + half
    return Pose2D(pose.x + chord * math.cos(heading), pose.y + chord * math.sin(heading),
                  pose.yaw + omega * dt)


def integrate_wheels(pose: Pose2D, geometry: DiffDriveGeometry, left: WheelTrajectory, right: WheelTrajectory,
                     dt: float, substeps: int = SUBSTEPS) -> Pose2D:
    """Pose after dt (s) when the wheel speeds follow ``left`` and ``right`` over [0, dt].

    Heading exact; position by composite 4-point Gauss-Legendre on ``substeps`` sub-steps (see module doc).
    With T = 0.1 s and the eq. 12 servo the default 4 sub-steps are exact to rounding (tests).
    """
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ValueError(f'substeps must be an integer >= 1, got {substeps!r}')
    t, w = quadrature(dt, substeps)
    x, y, yaw = advance_pose(pose.x, pose.y, pose.yaw, (left.speed(t), right.speed(t)),
                             (left.integral(t), right.integral(t)),
                             (float(left.integral(dt)), float(right.integral(dt))), w, geometry)
    return Pose2D(float(x), float(y), float(yaw))


def advance_pose(x, y, yaw, speeds, angles, ends, weights, geometry: DiffDriveGeometry):
    """The pose after a period that starts at (x, y, yaw), given the (left, right) wheels' ``speeds``
    (rad/s) and ``angles`` travelled (rad) at the quadrature nodes (the last axis), their angles at the
    period's end ``ends`` and the nodes' ``weights``: the heading exact, the position by the quadrature.
    On one pose or on arrays of them (the batched runner's)."""
    r, b = geometry.wheel_radius, geometry.wheel_separation
    yaw_q = np.asarray(yaw)[..., None] + r / b * (angles[1] - angles[0])
    v = r * (speeds[1] + speeds[0]) / 2
    return (x + np.sum(weights * v * np.cos(yaw_q), axis=-1),
            y + np.sum(weights * v * np.sin(yaw_q), axis=-1), yaw + r / b * (ends[1] - ends[0]))
