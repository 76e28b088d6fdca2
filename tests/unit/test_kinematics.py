"""Diff-drive kinematics against closed-form circles and lines and against fine Euler / RK4 integration."""
import math
from decimal import Decimal, getcontext

import numpy as np
import pytest

from dr_ugv_ros.convert import yaw_to_quaternion
from dr_ugv_sim.kinematics import (
    DiffDriveGeometry,
    Pose2D,
    integrate_twist,
    integrate_wheels,
)
from dr_ugv_sim.servo import ServoSegment

HALF_PI = '1.570796326794896619231321691639751442098584699687552910487'
GEOM = DiffDriveGeometry(wheel_radius=0.05, wheel_separation=0.25)


def as_array(p: Pose2D) -> np.ndarray:
    return np.array([p.x, p.y, p.yaw])


def rk4(f, x0: np.ndarray, dt: float, n: int) -> np.ndarray:
    """Classical RK4 of x' = f(t, x) over [0, dt] in n steps."""
    h, x = dt / n, np.array(x0, dtype=float)
    for j in range(n):
        t = j * h
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def unicycle(v, omega):
    return lambda t, x: np.array([v(t) * math.cos(x[2]), v(t) * math.sin(x[2]), omega(t)])


def test_twist_of_wheel_speeds():
    assert GEOM.twist(2.0, 2.0) == pytest.approx((0.1, 0.0))
    assert GEOM.twist(-1.0, 1.0) == pytest.approx((0.0, 0.4))  # spin in place, CCW
    assert GEOM.twist(1.0, 3.0) == pytest.approx((0.1, 0.4))


def test_quarter_and_full_circle():
    v, omega = 0.2, 0.5
    radius = v / omega
    quarter = integrate_twist(Pose2D(1.0, 2.0, 0.0), v, omega, math.pi / 2 / omega)
    assert as_array(quarter) == pytest.approx([1.0 + radius, 2.0 + radius, math.pi / 2], abs=1e-14)
    start = Pose2D(0.3, -0.4, 2.0)
    p = start
    for _ in range(100):  # a full turn in 100 steps
        p = integrate_twist(p, v, omega, 2 * math.pi / omega / 100)
    assert (p.x, p.y) == pytest.approx((start.x, start.y), abs=1e-13)
    assert p.yaw == pytest.approx(start.yaw + 2 * math.pi, abs=1e-13)


def _dsin(x: Decimal) -> Decimal:
    """sin by its Taylor series in 60-digit decimal arithmetic (|x| < 2 here)."""
    term, total, n = x, x, 1
    while abs(term) > Decimal(10) ** -58:
        term = -term * x * x / ((2 * n) * (2 * n + 1))
        total, n = total + term, n + 1
    return total


@pytest.mark.parametrize('omega', [0.0, 1e-14, 1e-9, 1e-5, 1e-2, 0.3])
def test_arc_matches_a_60_digit_reference_down_to_the_straight_line(omega):
    # (v/omega)(sin(yaw + omega dt) - sin yaw) evaluated in 60 digits: no cancellation at small omega.
    getcontext().prec = 60
    x0, y0, yaw, v, dt = 1.0, 1.0, 0.7, 0.3, 1.0
    p = integrate_twist(Pose2D(x0, y0, yaw), v, omega, dt)
    if omega == 0.0:
        ref = (x0 + v * dt * math.cos(yaw), y0 + v * dt * math.sin(yaw))
    else:
        Y, W, R = Decimal(yaw), Decimal(omega) * Decimal(dt), Decimal(v) / Decimal(omega)
        quarter = Decimal(HALF_PI)  # cos a = sin(a + pi/2)
        ref = (float(Decimal(x0) + R * (_dsin(Y + W) - _dsin(Y))),
               float(Decimal(y0) + R * (_dsin(Y + quarter) - _dsin(Y + W + quarter))))
    assert (p.x, p.y) == pytest.approx(ref, rel=0, abs=4e-16)
    assert p.yaw == yaw + omega * dt


def test_twist_integration_is_the_limit_of_euler_and_rk4():
    v, omega, dt = 0.15, 1.3, 0.8
    exact = as_array(integrate_twist(Pose2D(0.2, 0.1, -0.4), v, omega, dt))
    f = unicycle(lambda t: v, lambda t: omega)
    errors = []
    for n in (100, 200, 400, 800):
        x, h = np.array([0.2, 0.1, -0.4]), dt / n
        for _ in range(n):
            x = x + h * f(0, x)
        errors.append(np.max(np.abs(x - exact)))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert ratios == pytest.approx(2.0, rel=0.02)  # first-order convergence to our value
    assert rk4(f, np.array([0.2, 0.1, -0.4]), dt, 200) == pytest.approx(exact, abs=1e-12)


def servo_segments():
    left = ServoSegment(start=0.4, target=1.3, tau=0.1235)
    right = ServoSegment(start=1.1, target=-0.2, tau=0.11)
    return left, right


def test_wheel_trajectory_integration_matches_rk4():
    left, right = servo_segments()
    start, dt = Pose2D(0.5, -0.2, 1.0), 0.1
    r, b = GEOM.wheel_radius, GEOM.wheel_separation
    f = unicycle(lambda t: r * (right.speed(t) + left.speed(t)) / 2,
                 lambda t: r * (right.speed(t) - left.speed(t)) / b)
    reference = rk4(f, as_array(start), dt, 1000)
    assert as_array(integrate_wheels(start, GEOM, left, right, dt)) == pytest.approx(reference, abs=1e-13)


def test_wheel_trajectory_quadrature_converges_at_high_order():
    left, right = servo_segments()
    geom = DiffDriveGeometry(wheel_radius=0.5, wheel_separation=0.25)  # sharp turns to make errors visible
    start, dt = Pose2D(), 1.5
    exact = as_array(integrate_wheels(start, geom, left, right, dt, substeps=256))
    errors = [np.max(np.abs(as_array(integrate_wheels(start, geom, left, right, dt, substeps=n)) - exact))
              for n in (8, 16, 32)]
    # O(h^8) asymptotically (ratio 256); > 64 per halving already rules out any method of order <= 6.
    assert errors[0] / errors[1] > 64 and errors[1] / errors[2] > 64 and errors[2] < 1e-11


def test_constant_wheel_speeds_give_the_arc():
    left, right = ServoSegment(0.8, 0.8, 0.1), ServoSegment(2.0, 2.0, 0.1)
    v, omega = GEOM.twist(0.8, 2.0)
    start = Pose2D(0.1, 0.2, 0.3)
    expected = as_array(integrate_twist(start, v, omega, 0.7))
    assert as_array(integrate_wheels(start, GEOM, left, right, 0.7)) == pytest.approx(expected, abs=1e-14)


def test_heading_is_exact_from_the_wheel_angles():
    left, right = servo_segments()
    p = integrate_wheels(Pose2D(yaw=0.2), GEOM, left, right, 0.1, substeps=1)
    dtheta_l = 1.3 * 0.1 + (0.4 - 1.3) * 0.1235 * (1 - math.exp(-0.1 / 0.1235))
    dtheta_r = -0.2 * 0.1 + (1.1 + 0.2) * 0.11 * (1 - math.exp(-0.1 / 0.11))
    assert p.yaw == pytest.approx(0.2 + 0.05 / 0.25 * (dtheta_r - dtheta_l), abs=1e-15)


def test_quaternion_from_yaw_rotates_x_onto_the_heading():
    for yaw in (0.0, 0.5, -2.0, math.pi, 7.0):
        x, y, z, w = yaw_to_quaternion(yaw)
        assert (x, y) == (0.0, 0.0) and z * z + w * w == pytest.approx(1.0)
        # First column of the rotation matrix of (x, y, z, w): (1 - 2(y^2 + z^2), 2(xy + zw), 2(xz - yw)).
        assert (1 - 2 * z * z, 2 * z * w) == pytest.approx((math.cos(yaw), math.sin(yaw)), abs=1e-15)


@pytest.mark.parametrize('kwargs, name', [
    ({'wheel_radius': 0.0}, 'wheel_radius'), ({'wheel_separation': -0.1}, 'wheel_separation'),
    ({'wheel_radius': math.inf}, 'wheel_radius'),
])
def test_invalid_geometry_is_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        DiffDriveGeometry(**kwargs)


def test_invalid_pose_and_substeps():
    with pytest.raises(ValueError, match='yaw'):
        Pose2D(0.0, 0.0, math.nan)
    left, right = servo_segments()
    with pytest.raises(ValueError, match='substeps'):
        integrate_wheels(Pose2D(), GEOM, left, right, 0.1, substeps=0)
