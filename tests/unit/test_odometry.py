"""Wheel odometry (dr_ugv_control.odometry) against the analytic arc of constant wheel speeds, the rolling
mean by hand, and the simulator's exact pose; its correction by a position sample."""
import math

import numpy as np
import pytest

from dr_ugv_control.odometry import MIN_DT, OdometryParams, WheelOdometry
from dr_ugv_sim.diff_drive import DiffDriveParams, DiffDriveSim

R, B, T = 0.035, 0.15, 0.1


def drive(odo, w_left, w_right, n, t0=0.0, angles=(0.0, 0.0)):
    """n updates at T of constant wheel speeds (rad/s), from angles, the first update at t0."""
    for k in range(n + 1):
        t = t0 + k * T
        moved = (angles[0] + w_left * k * T, angles[1] + w_right * k * T)
        feedback = moved if odo.params.position_feedback else (w_left, w_right)
        odo.update(*feedback, t)


@pytest.mark.parametrize('position_feedback', [True, False])
def test_constant_wheel_speeds_follow_the_analytic_circle(position_feedback):
    w_l, w_r = 2.0, 3.0
    odo = WheelOdometry(OdometryParams(wheel_separation=B, wheel_radius=R,
                                       position_feedback=position_feedback))
    drive(odo, w_l, w_r, 50, angles=(1.3, -0.4))
    v, omega, t = R * (w_l + w_r) / 2, R * (w_r - w_l) / B, 50 * T
    radius = v / omega
    assert odo.heading == pytest.approx(omega * t, abs=1e-12)
    assert odo.x == pytest.approx(radius * math.sin(omega * t), abs=1e-12)
    assert odo.y == pytest.approx(radius * (1 - math.cos(omega * t)), abs=1e-12)
    assert (odo.linear, odo.angular) == (pytest.approx(v, abs=1e-12), pytest.approx(omega, abs=1e-12))


def test_straight_ahead_uses_runge_kutta_and_is_exact():
    odo = WheelOdometry(OdometryParams(), heading=0.3)
    drive(odo, 4.0, 4.0, 20)
    d = 4.0 * 0.035 * 20 * T
    assert (odo.x, odo.y, odo.heading) == (pytest.approx(d * math.cos(0.3), abs=1e-12),
                                           pytest.approx(d * math.sin(0.3), abs=1e-12), 0.3)


def test_the_twist_is_the_rolling_mean_of_the_last_updates():
    odo = WheelOdometry(OdometryParams(velocity_rolling_window_size=4))
    drive(odo, 1.0, 1.0, 6)                                   # v = 0.035 m/s for 6 updates
    for k in range(1, 4):                                     # then 0.07 m/s
        odo.update(1.0 * 6 * T + 2.0 * k * T, 1.0 * 6 * T + 2.0 * k * T, (6 + k) * T)
        assert odo.linear == pytest.approx(R * (1.0 * (4 - k) + 2.0 * k) / 4, abs=1e-12)
    assert odo.angular == 0.0


def test_an_update_too_soon_or_the_first_is_not_integrated():
    odo = WheelOdometry(OdometryParams())
    assert odo.update(5.0, 5.0, 1.0) is False and (odo.x, odo.y) == (0.0, 0.0)   # the first angles: origin
    assert odo.update(6.0, 6.0, 1.0 + MIN_DT / 2) is False
    assert odo.update(6.0, 6.0, 1.1) is True and odo.x == pytest.approx(R, abs=1e-12)


def test_on_the_simulator_the_odometry_drifts_from_the_exact_pose_by_its_arcs_alone():
    """The simulator moves the robot along the servos' exact, varying speeds; the odometry assumes a
    constant curvature over each period: over 40 s of changing commands (0.9 m) it stays within 50 um,
    and a position sample every 3 periods (the correction) keeps it closer still."""
    rng = np.random.default_rng(0)
    u = np.repeat(rng.uniform(0, 11, (40, 2)), 10, axis=0)   # a new pair of voltages every second
    worst_of = {}
    for every in (None, 3):
        sim = DiffDriveSim(DiffDriveParams())
        start = sim.state()
        odo = WheelOdometry(OdometryParams(), start.pose.x, start.pose.y, start.pose.yaw)
        odo.update(start.left.angle, start.right.angle, start.t)
        worst = 0.0
        for k, (ul, ur) in enumerate(u, start=1):
            s = sim.step(ul, ur)
            odo.update(s.left.angle, s.right.angle, s.t)
            worst = max(worst, math.hypot(odo.x - s.pose.x, odo.y - s.pose.y))
            if every and k % every == 0:
                odo.correct(s.pose.x, s.pose.y, s.pose.yaw)
        worst_of[every] = worst
    assert 0 < worst_of[3] < worst_of[None] < 5e-5
    odo.correct(1.0, 2.0, 0.5)
    assert (odo.x, odo.y, odo.heading) == (1.0, 2.0, 0.5)


@pytest.mark.parametrize('field, value', [('wheel_radius', 0.0), ('wheel_separation', math.nan),
                                          ('velocity_rolling_window_size', 0)])
def test_bad_parameters_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        OdometryParams(**{field: value})
