"""Tests of dr_ugv_pursuit.pursuit: hand-computed commands and a closed loop on the H path."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dr_ugv_control.cmd_vel import CmdVelParams, limit_wheel_speeds, wheel_speeds
from dr_ugv_pursuit.path import Polyline, h_path
from dr_ugv_pursuit.pursuit import Mode, PurePursuit, PursuitParams, approach_speed, curvature
from dr_ugv_sim.kinematics import DiffDriveGeometry

P = PursuitParams()
LINE = Polyline([(0.0, 0.0), (2.0, 0.0)])


# --- parameters -------------------------------------------------------------------------------------------

def test_defaults_are_consistent_with_the_paper_servo():
    # Eq. 12: 0.1276 rad/s per volt at 11.1 V is the wheel's steady-state ceiling.
    assert P.wheel_speed_limit < 0.1276 * 11.1
    assert P.desired_linear_vel / P.wheel_radius < P.wheel_speed_limit
    assert P.rotate_to_heading_angular_vel * P.wheel_separation / 2 / P.wheel_radius <= P.wheel_speed_limit


@pytest.mark.parametrize('name', [f.name for f in dataclasses.fields(PursuitParams)])
@pytest.mark.parametrize('bad', [0.0, -1.0, math.nan, math.inf, True, '1'])
def test_each_invalid_parameter_is_named(name, bad):
    with pytest.raises(ValueError, match=f'^{name} must be'):
        PursuitParams(**{name: bad})


@pytest.mark.parametrize('value', [0.035, 10.0, 10.5, 20.0])
@pytest.mark.parametrize('name', ['wheel_radius', 'wheel_separation'])
def test_the_planner_the_simulator_and_the_front_end_accept_the_same_geometry(name, value):
    # a robot the planner steers must be one the simulator can drive and the front end can command
    verdicts = []
    for params in (PursuitParams, DiffDriveGeometry, CmdVelParams):
        try:
            params(**{name: value})
            verdicts.append('accepted')
        except ValueError as err:
            verdicts.append(str(err))
    assert len(set(verdicts)) == 1, verdicts
    assert (verdicts[0] == 'accepted') == (value <= 10.0)


@pytest.mark.parametrize('kwargs, name', [
    ({'min_approach_linear_velocity': 0.05}, 'min_approach_linear_velocity'),
    ({'desired_linear_vel': 0.05}, 'desired_linear_vel'),  # 0.05 / 0.035 = 1.43 rad/s > 1.2 rad/s
    ({'rotate_exit_angle': 1.0}, 'rotate_exit_angle'),
    ({'rotate_enter_angle': 3.5}, 'rotate_enter_angle'),
])
def test_inconsistent_parameters_are_named(kwargs, name):
    with pytest.raises(ValueError, match=f'^{name} must be'):
        PursuitParams(**kwargs)


# --- pure functions ---------------------------------------------------------------------------------------

def test_curvature_hand_cases_and_circle_through_carrot():
    assert curvature(0.15, 0.0) == 0.0
    assert curvature(0.0, 0.5) == pytest.approx(4.0)  # carrot abeam: a half circle of diameter 0.5
    assert curvature(1.0, 1.0) == pytest.approx(1.0)
    assert curvature(0.0, 0.0) == 0.0
    rng = np.random.default_rng(1)
    for x_c, y_c in rng.uniform(-1.0, 1.0, size=(50, 2)):
        k = curvature(x_c, y_c)
        # The circle tangent to +x at the origin has its centre at (0, 1/k); the carrot lies on it.
        assert math.hypot(x_c, y_c - 1.0 / k) == pytest.approx(abs(1.0 / k))


def test_wheel_speeds_invert_the_forward_kinematics():
    assert wheel_speeds(0.03, 0.0, 0.035, 0.15) == pytest.approx((0.03 / 0.035,) * 2)
    assert wheel_speeds(0.0, 0.4, 0.035, 0.15) == pytest.approx((-0.4 * 0.075 / 0.035, 0.4 * 0.075 / 0.035))
    w_l, w_r = wheel_speeds(0.02, -0.3, 0.035, 0.15)
    assert 0.035 * (w_l + w_r) / 2 == pytest.approx(0.02)
    assert 0.035 * (w_r - w_l) / 0.15 == pytest.approx(-0.3)


def test_wheel_limit_is_one_common_factor_that_keeps_the_curvature():
    assert limit_wheel_speeds(0.5, -1.0, 1.2) == (0.5, -1.0, 1.0)
    w_l, w_r, f = limit_wheel_speeds(2.4, 0.6, 1.2)
    assert (w_l, w_r, f) == pytest.approx((1.2, 0.3, 0.5))
    # Curvature of a diff drive is (2/b) (w_r - w_l) / (w_r + w_l): the common factor keeps it,
    # clipping each wheel to the limit (ros2_controllers #470) would not.
    def kappa(a, b):
        return (2 / 0.15) * (b - a) / (b + a)
    assert kappa(w_l, w_r) == pytest.approx(kappa(2.4, 0.6))
    assert kappa(min(2.4, 1.2), 0.6) != pytest.approx(kappa(2.4, 0.6))


def test_approach_speed_hand_values():
    assert approach_speed(0.03, 1.0, 0.1, 0.01) == 0.03
    assert approach_speed(0.03, 0.05, 0.1, 0.01) == pytest.approx(0.015)
    assert approach_speed(0.03, 0.0, 0.1, 0.01) == 0.01


# --- one sample at a time ---------------------------------------------------------------------------------

def test_on_path_drives_straight_at_nominal_speed():
    cmd = PurePursuit(LINE).update(0.5, 0.0, 0.0)
    assert cmd.mode is Mode.TRACK and not cmd.goal_reached
    assert cmd.lookahead_point == pytest.approx((0.65, 0.0))
    assert (cmd.v, cmd.omega) == pytest.approx((0.03, 0.0))
    assert (cmd.wheel_left, cmd.wheel_right) == pytest.approx((0.03 / 0.035,) * 2)
    assert (cmd.progress, cmd.segment, cmd.remaining_length) == pytest.approx((0.5, 0, 1.5))


def test_left_of_path_turns_right_by_hand():
    cmd = PurePursuit(LINE).update(0.5, 0.05, 0.1)
    # Carrot (0.65, 0) seen from (0.5, 0.05) with yaw 0.1, rotated into base_link.
    x_c = math.cos(0.1) * 0.15 + math.sin(0.1) * -0.05
    y_c = -math.sin(0.1) * 0.15 + math.cos(0.1) * -0.05
    omega = 0.03 * 2 * y_c / (x_c**2 + y_c**2)
    assert cmd.cross_track_error == pytest.approx(0.05)
    assert cmd.heading_error == pytest.approx(-0.1)
    assert cmd.omega == pytest.approx(omega) and omega < 0
    assert cmd.wheel_left == pytest.approx((0.03 - omega * 0.075) / 0.035)
    assert cmd.wheel_right == pytest.approx((0.03 + omega * 0.075) / 0.035)


def test_large_curvature_is_limited_by_a_common_factor():
    cmd = PurePursuit(LINE).update(0.5, 0.1, 0.0)
    kappa = 2 * -0.1 / (0.15**2 + 0.1**2)
    assert max(abs(cmd.wheel_left), abs(cmd.wheel_right)) == pytest.approx(P.wheel_speed_limit)
    assert cmd.omega / cmd.v == pytest.approx(kappa)
    assert cmd.v < P.desired_linear_vel


def test_lookahead_goes_round_a_corner_by_arc_length():
    corner = Polyline([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)])
    cmd = PurePursuit(corner).update(0.9, 0.0, 0.0)
    assert cmd.lookahead_point == pytest.approx((1.0, 0.05))


def test_lookahead_stops_at_a_cusp_until_it_is_reached():
    out_back = Polyline([(0.0, 0.0), (1.0, 0.0), (0.0, 0.0)])
    pp = PurePursuit(out_back)
    cmd = pp.update(0.9, 0.0, 0.0)
    assert cmd.lookahead_point == pytest.approx((1.0, 0.0))
    assert cmd.v == pytest.approx(0.03 * 0.1 / 0.1)
    cmd = pp.update(0.965, 0.0, 0.0)  # 35 mm short: not yet within cusp_tolerance = 30 mm
    assert cmd.lookahead_point == pytest.approx((1.0, 0.0)) and cmd.progress == pytest.approx(0.965)
    cmd = pp.update(0.98, 0.0, 0.0)
    # Reached: the return leg opens; the robot is 2 cm from the cusp along it, the carrot 15 cm
    # further, straight behind the robot, so it turns in place.
    assert cmd.progress == pytest.approx(1.02) and cmd.segment == 1
    assert cmd.lookahead_point == pytest.approx((0.83, 0.0))
    assert cmd.mode is Mode.ROTATE and cmd.v == 0.0
    assert abs(cmd.omega) == pytest.approx(P.rotate_to_heading_angular_vel)
    assert cmd.wheel_left == pytest.approx(-cmd.wheel_right)


def test_lookahead_stops_at_the_end():
    cmd = PurePursuit(LINE).update(1.9, 0.0, 0.0)
    assert cmd.lookahead_point == pytest.approx((2.0, 0.0)) and cmd.remaining_length == pytest.approx(0.1)


def test_progress_is_forward_only_and_bounded_by_the_window():
    pp = PurePursuit(LINE)
    assert pp.update(0.5, 0.0, 0.0).progress == pytest.approx(0.5)
    assert pp.update(0.3, 0.0, 0.0).progress == pytest.approx(0.5)  # moved back: progress stays
    assert pp.update(1.5, 0.0, 0.0).progress == pytest.approx(0.5 + P.search_window)  # jumped far ahead


def test_retraced_leg_is_not_taken_before_the_reversal():
    out_back = Polyline([(0.0, 0.0), (1.0, 0.0), (0.0, 0.0)])
    pp = PurePursuit(out_back)
    for x in np.arange(0.0, 0.9, 0.01):
        cmd = pp.update(x, 0.01, 0.0)
        # Same 1 cm from both legs; the outgoing one is the one being driven.
        assert cmd.segment == 0 and cmd.progress == pytest.approx(x)
        assert cmd.cross_track_error == pytest.approx(0.01) and cmd.omega < 0


def test_a_return_leg_nearer_than_the_driven_one_stays_closed_until_the_cusp():
    # The return leg runs back 1 cm off the outgoing one: at (0.9, 3 mm) it is 2 mm away (s = 1.1),
    # the driven leg 3 mm (s = 0.9). Both lie inside the search window; the cusp keeps it shut.
    narrow = Polyline([(0.0, 0.0), (1.0, 0.0), (0.0, 0.01)])
    assert narrow.project((0.9, 0.003), 0.9, 1.2).segment == 1
    pp = PurePursuit(narrow)
    pp.update(0.8, 0.003, 0.0)
    cmd = pp.update(0.9, 0.003, 0.0)
    assert (cmd.segment, cmd.progress, cmd.cross_track_error) == (0, pytest.approx(0.9), pytest.approx(0.003))


def test_rotate_mode_has_hysteresis_and_a_proportional_rate():
    pp = PurePursuit(LINE)
    # On the line at x = 0.5 the carrot is dead ahead, so the bearing alpha is -yaw.
    modes = [(pp.update(0.5, 0.0, yaw).mode, pp.mode) for yaw in (0.5, -1.1, 0.5, 0.2, 0.1, 0.5, 0.9)]
    assert [m for m, _ in modes] == [Mode.TRACK, Mode.ROTATE, Mode.ROTATE, Mode.ROTATE, Mode.TRACK,
                                     Mode.TRACK, Mode.TRACK]
    pp.reset()
    assert pp.update(0.5, 0.0, -1.1).omega == pytest.approx(P.rotate_to_heading_angular_vel)  # capped
    assert pp.update(0.5, 0.0, -0.3).omega == pytest.approx(P.rotate_gain * 0.3)
    assert pp.update(0.5, 0.0, 0.3).omega == pytest.approx(-P.rotate_gain * 0.3)


def test_rotation_direction_is_kept_while_the_carrot_is_behind():
    pp = PurePursuit(LINE)
    first = pp.update(0.5, 0.0, math.pi - 0.01)  # alpha = -(pi - 0.01): turn clockwise
    second = pp.update(0.5, 0.0, math.pi + 0.01)  # alpha wraps to +(pi - 0.01): keep turning clockwise
    assert first.mode is second.mode is Mode.ROTATE
    assert first.omega < 0 and second.omega < 0


def test_goal_latches_and_commands_zero():
    pp = PurePursuit(LINE)
    pp.update(1.9, 0.0, 0.0)
    cmd = pp.update(1.985, 0.0, 0.0)
    assert cmd.goal_reached and cmd.mode is Mode.GOAL
    assert (cmd.wheel_left, cmd.wheel_right, cmd.v, cmd.omega) == (0.0, 0.0, 0.0, 0.0)
    later = pp.update(1.8, 0.1, 2.0)  # pushed away: stays stopped
    assert later.goal_reached and (later.wheel_left, later.wheel_right) == (0.0, 0.0)


def test_goal_on_overshoot_past_the_end():
    pp = PurePursuit(LINE)
    pp.update(1.9, 0.0, 0.0)
    assert not pp.update(1.99, 0.04, 0.0).goal_reached  # 4 cm off, the end still ahead: not there yet
    assert pp.update(2.01, 0.04, 0.0).goal_reached  # the end is now behind


def test_goal_needs_progress_on_a_path_that_ends_where_it_starts():
    cmd = PurePursuit(h_path()).update(0.0, 0.0, math.pi / 2)
    assert not cmd.goal_reached and cmd.remaining_length == pytest.approx(6.0)
    assert cmd.lookahead_point == pytest.approx((0.0, 0.15))


def test_update_rejects_non_finite_pose():
    with pytest.raises(ValueError, match='pose must be finite'):
        PurePursuit(LINE).update(math.nan, 0.0, 0.0)


# --- closed loop on the H path ----------------------------------------------------------------------------

def unicycle_step(x: float, y: float, th: float, v: float, omega: float,
                  dt: float) -> tuple[float, float, float]:
    """Exact unicycle motion for constant v, omega over dt."""
    if abs(omega) < 1e-12:
        return x + v * dt * math.cos(th), y + v * dt * math.sin(th), th
    return (x + v / omega * (math.sin(th + omega * dt) - math.sin(th)),
            y - v / omega * (math.cos(th + omega * dt) - math.cos(th)), th + omega * dt)


def run_h(n: int, tau: float, t_end: float = 260.0, T: float = 0.1, substeps: int = 10):
    """Closed loop: pursuit every n*T, wheel references held in between, wheels ideal (tau = 0) or
    first-order lags of time constant tau (s, eq. 12) updated exactly on each substep."""
    path = h_path(1.0, 1.0)
    pp = PurePursuit(path)
    x, y, th = 0.0, 0.0, math.pi / 2
    ref = np.zeros(2)
    w = np.zeros(2)
    dt = T / substeps
    log = []
    for k in range(int(round(t_end / T))):
        if k % n == 0:
            cmd = pp.update(x, y, th)
            ref = np.array([cmd.wheel_left, cmd.wheel_right])
            log.append((k * T, x, y, th, cmd))
        for _ in range(substeps):
            w = ref if tau == 0 else w + (ref - w) * (1.0 - math.exp(-dt / tau))
            v = P.wheel_radius * (w[0] + w[1]) / 2
            omega = P.wheel_radius * (w[1] - w[0]) / P.wheel_separation
            x, y, th = unicycle_step(x, y, th, v, omega, dt)
    return path, log, (x, y, th)


@pytest.mark.parametrize('n, tau', [(1, 0.0), (3, 0.0), (10, 0.0), (3, 0.1235)])
def test_closed_loop_drives_the_whole_h_and_stops(n, tau):
    path, log, final = run_h(n, tau)
    t = np.array([row[0] for row in log])
    xy = np.array([row[1:3] for row in log])
    cmds = [row[4] for row in log]
    progress = np.array([c.progress for c in cmds])
    tracking = np.array([c.mode is Mode.TRACK for c in cmds])

    # Reaches the end (the H ends at its start, the origin) and latches the goal.
    goal = next(i for i, c in enumerate(cmds) if c.goal_reached)
    assert np.hypot(*final[:2]) <= P.goal_tolerance
    assert progress[-1] >= path.length - P.goal_tolerance
    # After the goal: zero references for the 30+ s left. A first-order wheel lag coasts at most
    # v0 * tau from the speed v0 it was commanded last; the robot stands still from 2 s (16 tau) on.
    assert t[-1] - t[goal] > 30.0
    assert all(c.goal_reached and (c.wheel_left, c.wheel_right) == (0.0, 0.0) for c in cmds[goal:])
    assert np.hypot(*(xy[goal:] - xy[goal]).T).max() <= cmds[goal - 1].v * tau + 1e-9
    settled = t >= t[goal] + 2.0
    assert np.abs(xy[settled] - xy[settled][0]).max() < 1e-6

    # Distance to the path, by brute force on a 1 mm resampling. At a 90° corner the carrot and
    # the progress point are both within arc length L of the corner; the chord between them is at
    # most L/4 from the legs, and the robot's arc stays inside that chord.
    dense = np.array([path.point_at(s) for s in np.linspace(0.0, path.length, 6001)])
    dist = np.array([np.hypot(*(dense - p).T).min() for p in xy])
    assert dist.max() < P.lookahead_dist / 4
    # The windowed projection is never nearer than the whole path (0.5 mm resampling error). While
    # driving it is the nearest point, except that a lagging wheel coasts on by min_approach_speed *
    # tau past the point where a cusp was reached, and progress never goes back to it.
    cross = np.abs([c.cross_track_error for c in cmds])
    assert np.all(cross >= dist - 5e-4)
    assert np.all(cross[tracking] <= dist[tracking] + P.min_approach_linear_velocity * tau + 1e-9)

    # Progress is monotone and moves at most one sample's travel plus a switch of nearest leg:
    # at a corner cut by d, or a cusp reached within cusp_tolerance, the nearest point moves by
    # at most twice that distance. A leap to another part of the H would be far longer.
    steps = np.diff(progress)
    assert np.all(steps >= 0.0)
    assert steps.max() <= P.desired_linear_vel * n * 0.1 + 2 * max(P.cusp_tolerance, dist.max()) + 1e-9

    # Retraced legs: while tracking, the leg the progress point is on always points the way the
    # robot drives; the antiparallel leg through the same place would give a heading error of ~pi.
    assert max(abs(c.heading_error) for c, tr in zip(cmds, tracking, strict=True) if tr) < math.pi / 2
    segments = [c.segment for c in cmds]
    assert segments == sorted(segments) and set(segments) == set(range(path.n_segments))

    # Rotate in place exactly once per reversal (no chattering), and only there.
    entries = [i for i in range(1, len(cmds))
               if cmds[i].mode is Mode.ROTATE and cmds[i - 1].mode is Mode.TRACK]
    assert len(entries) == len(path.cusps()) == 3
    for i, s_cusp in zip(entries, path.cusps(), strict=True):
        assert np.hypot(*(xy[i] - path.point_at(s_cusp))) <= P.cusp_tolerance
