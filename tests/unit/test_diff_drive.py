"""The composed robot against closed forms: straight run, spin in place, disturbance and command timeout."""
import math

import pytest

from dr_ugv_sim.diff_drive import DiffDriveParams, DiffDriveSim, OutputDisturbance, held_command
from dr_ugv_sim.kinematics import DiffDriveGeometry, Pose2D
from dr_ugv_sim.servo import ServoParams

K, TAU, T = 0.1276, 0.1235, 0.1
LINEAR = ServoParams(dead_zone=0.0, saturation=math.inf)
GEOM = DiffDriveGeometry(wheel_radius=0.05, wheel_separation=0.2)


def test_equal_commands_drive_straight_by_the_wheel_angle():
    start = Pose2D(1.0, -1.0, math.pi / 3)
    sim = DiffDriveSim(DiffDriveParams(left=LINEAR, right=LINEAR, geometry=GEOM, initial_pose=start))
    for _ in range(20):
        s = sim.step(6.0, 6.0)
    t = 2.0
    distance = 0.05 * K * 6.0 * (t - TAU * (1 - math.exp(-t / TAU)))
    assert (s.k, s.t) == (20, pytest.approx(t))
    assert (s.pose.x, s.pose.y) == pytest.approx((1.0 + distance / 2, -1.0 + distance * math.sqrt(3) / 2),
                                                 abs=1e-13)
    assert s.pose.yaw == pytest.approx(math.pi / 3, abs=1e-15)
    assert s.left.speed == pytest.approx(K * 6 * (1 - math.exp(-t / TAU)), abs=1e-12) and s.left == s.right


def test_opposite_commands_spin_in_place():
    sim = DiffDriveSim(DiffDriveParams(left=LINEAR, right=LINEAR, geometry=GEOM))
    for _ in range(30):
        s = sim.step(-5.0, 5.0)
    angle = K * 5.0 * (3.0 - TAU * (1 - math.exp(-3.0 / TAU)))
    assert (s.pose.x, s.pose.y) == pytest.approx((0.0, 0.0), abs=1e-15)
    assert s.pose.yaw == pytest.approx(0.05 / 0.2 * 2 * angle, abs=1e-12)
    assert s.right.angle == pytest.approx(angle, abs=1e-12)
    assert s.left.angle == pytest.approx(-angle, abs=1e-12)


def test_steady_turn_is_a_circle_of_the_twist_radius():
    sim = DiffDriveSim(DiffDriveParams(geometry=GEOM))
    for _ in range(100):  # settle: 10 s >> tau
        s = sim.step(4.0, 8.0)
    v, omega = GEOM.twist(K * 3.5, K * 7.5)
    centre = (s.pose.x - v / omega * math.sin(s.pose.yaw), s.pose.y + v / omega * math.cos(s.pose.yaw))
    for _ in range(50):
        s = sim.step(4.0, 8.0)
        assert math.hypot(s.pose.x - centre[0], s.pose.y - centre[1]) == pytest.approx(v / omega, abs=1e-9)


def test_measurement_disturbance_enters_the_measured_speed_only():
    d = OutputDisturbance(amplitude=2.0, omega=0.2, acts_on='measurement')
    quiet = DiffDriveSim(DiffDriveParams())
    noisy = DiffDriveSim(DiffDriveParams(disturbance=d))
    for _ in range(37):
        a, b = quiet.step(5.0, 3.0), noisy.step(5.0, 3.0)
    assert b.pose == a.pose and b.left.speed == a.left.speed
    assert b.left.measured_speed == pytest.approx(a.left.speed + 2 * math.sin(0.2 * 3.7), abs=1e-15)
    assert b.right.measured_speed - b.right.speed == pytest.approx(2 * math.sin(0.74), abs=1e-15)


def test_output_disturbance_moves_the_wheels_and_the_robot():
    # Zero commands: the wheels turn only by d, so the robot drives straight by r * integral of d.
    d = OutputDisturbance(amplitude=2.0, omega=0.2)
    sim = DiffDriveSim(DiffDriveParams(disturbance=d))
    for _ in range(37):
        s = sim.step(0.0, 0.0)
    t = 3.7
    angle = 2.0 / 0.2 * (1 - math.cos(0.2 * t))
    assert s.left.speed == s.left.measured_speed == pytest.approx(2 * math.sin(0.2 * t), abs=1e-12)
    assert s.left.angle == pytest.approx(angle, abs=1e-12)
    assert s.right.angle == pytest.approx(angle, abs=1e-12)
    r = sim.params.geometry.wheel_radius
    assert (s.pose.x, s.pose.y, s.pose.yaw) == pytest.approx((r * angle, 0.0, 0.0), abs=1e-12)
    with pytest.raises(ValueError, match='acts_on must be'):
        OutputDisturbance(acts_on='wheels')


def test_state_reports_voltage_current_energy_and_counters():
    sim = DiffDriveSim(DiffDriveParams())
    s0 = sim.state()
    assert (s0.k, s0.left.voltage, s0.left.current, s0.left.energy) == (0, 0.0, 0.0, 0.0)
    for _ in range(5):
        sim.step(15.0, 0.3)
    s = sim.state()
    assert s.left.voltage == 11.1 and s.left.time_saturated == pytest.approx(0.5)
    assert s.left.time_dead_zone == 0
    assert s.right.voltage == 0.3 and s.right.time_dead_zone == pytest.approx(0.5)
    assert s.right.current == pytest.approx(0.3 / 2.2)  # stalled in the dead zone: i = V / R_a
    assert s.right.energy == pytest.approx(0.3 ** 2 / 2.2 * 0.5)
    sim.reset()
    assert sim.state() == s0


def test_held_command_timeout():
    assert held_command(5.0, 1.0, 1.2, 0.25) == 5.0
    assert held_command(5.0, 1.0, 1.25, 0.25) == 5.0
    assert held_command(5.0, 1.0, 1.26, 0.25) == 0.0
    assert held_command(5.0, 1.0, 100.0, 0.0) == 5.0  # 0 disables the timeout
    assert held_command(5.0, None, 0.0, 0.0) == 0.0  # nothing received yet


@pytest.mark.parametrize('kwargs, name', [
    ({'period': -0.1}, 'period'), ({'command_timeout': -1.0}, 'command_timeout'),
    ({'command_timeout': math.nan}, 'command_timeout'),
])
def test_invalid_parameters_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        DiffDriveParams(**kwargs)
    with pytest.raises(ValueError, match='amplitude'):
        OutputDisturbance(amplitude=math.inf)
