"""The velocity front end (dr_ugv_control.cmd_vel): diff-drive inverse kinematics against the forward
kinematics of the simulator, the grid stamps and the timeout."""
import math

import pytest

from dr_ugv_control.cmd_vel import CmdVelFrontEnd, CmdVelParams
from dr_ugv_sim.kinematics import DiffDriveGeometry, Pose2D, integrate_twist

P = CmdVelParams(wheel_radius=0.035, wheel_separation=0.15, cmd_vel_timeout=0.5, wheel_speed_limit=1.2)


@pytest.mark.parametrize('v, omega', [(0.02, 0.0), (0.02, 0.1), (0.0, 0.3), (-0.01, -0.2)])
def test_the_references_drive_the_commanded_twist(v, omega):
    ref = CmdVelFrontEnd(P, 0.1).command(1.0, v, omega)
    g = DiffDriveGeometry(wheel_radius=P.wheel_radius, wheel_separation=P.wheel_separation)
    # forward kinematics, independent of the inverse: v = r (w_l + w_r)/2, omega = r (w_r - w_l)/b
    v_back = g.wheel_radius * (ref.left + ref.right) / 2
    omega_back = g.wheel_radius * (ref.right - ref.left) / g.wheel_separation
    assert (v_back, omega_back) == pytest.approx((v, omega), abs=1e-12)
    pose = integrate_twist(Pose2D(0.0, 0.0, 0.0), v_back, omega_back, 1.0)
    assert math.hypot(pose.x, pose.y) <= abs(v) + 1e-12


def test_a_twist_beyond_the_wheel_limit_keeps_its_curvature():
    ref = CmdVelFrontEnd(P, 0.1).command(0.0, 0.1, 0.5)          # 0.1 m/s needs 2.9 rad/s per wheel
    assert max(abs(ref.left), abs(ref.right)) == pytest.approx(P.wheel_speed_limit)
    # curvature omega / v = 2 (w_r - w_l) / (b (w_r + w_l)) unchanged
    assert 2 * (ref.right - ref.left) / (P.wheel_separation * (ref.right + ref.left)) == pytest.approx(5.0)


def test_a_command_goes_to_the_first_period_at_or_after_its_stamp():
    front = CmdVelFrontEnd(P, 0.1)
    assert [front.command(t, 0.01, 0.0).k for t in (0.0, 0.1, 0.1000000001, 0.15, 0.3)] == [0, 1, 1, 2, 3]


def test_the_timeout_stops_the_wheels_once_and_a_new_command_restarts_them():
    front = CmdVelFrontEnd(P, 0.1)
    assert front.expire(10.0) is None                              # nothing commanded yet
    front.command(1.0, 0.02, 0.0)
    assert front.expire(1.5) is None                               # 0.5 s old: not yet
    stop = front.expire(1.52)
    assert (stop.k, stop.left, stop.right) == (16, 0.0, 0.0)
    assert front.expire(2.0) is None                               # said once
    front.command(2.0, 0.02, 0.0)
    assert front.expire(2.4) is None and front.expire(2.6) is not None


def test_a_zero_timeout_never_stops_and_a_nonfinite_command_is_refused():
    front = CmdVelFrontEnd(CmdVelParams(cmd_vel_timeout=0.0), 0.1)
    front.command(0.0, 0.02, 0.0)
    assert front.expire(1e6) is None
    with pytest.raises(ValueError, match='finite'):
        front.command(0.0, math.nan, 0.0)
    with pytest.raises(ValueError, match='wheel_radius must be in'):
        CmdVelParams(wheel_radius=0.0)
