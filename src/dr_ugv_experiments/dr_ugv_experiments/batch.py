"""Many offline runs advanced together: the scenario runs of :mod:`.offline`, period by period, with the
wheel servos, the kinematics, the sensor gate and the wheel loops of every run as numpy arrays.

Per fast period k, in the order of :func:`.offline.run_offline`: the state at t_k, the gate's decision on
sample k, pure pursuit on the runs sampled at k, each wheel loop's u(k) (strategy under the stale-sample
rule), then the servos over [t_k, t_k+1) and the pose along their exact speeds. The rules are the cores'
own functions, called on arrays: the servo, actuator and energy (dr_ugv_sim.servo, dr_ugv_control.actuator,
dr_ugv_sim.energy), the kinematics and disturbance (.kinematics, .diff_drive), the gate's input and slow-grid
rules (dr_ugv_sim.gate.finite_input, dr_ugv_control.patterns.on_slow_grid), the wheel loops (each strategy's
runs as a bank of dr_ugv_control.strategies under dr_ugv_control.supervisor: the same objects as a node's,
on arrays) and pure pursuit's (dr_ugv_pursuit.pursuit). A run stops recording at its goal;
its result is the :class:`.offline.OfflineRun` of the single run, bit for bit (tests/unit/test_batch.py).
The runs share the period, path, geometry, pursuit settings and duration limit; everything else (strategy,
N, controllers, servos, disturbance, sensor) is per run.
No ROS import.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from dr_ugv_control.actuator import actuate, in_dead_zone, saturated
from dr_ugv_control.cmd_vel import limit_wheel_speeds, wheel_speeds
from dr_ugv_control.patterns import on_slow_grid
from dr_ugv_control.strategies import make_bank
from dr_ugv_control.supervisor import LoopSupervisor
from dr_ugv_control.synthesis import design
from dr_ugv_experiments.offline import OfflineRun
from dr_ugv_experiments.scenario import Scenario
from dr_ugv_pursuit.pursuit import (
    GOAL,
    ROTATE,
    TRACK,
    approach_speed,
    at_goal,
    curvature,
    next_mode,
    rotation_rate,
)
from dr_ugv_ros.interfaces import WHEELS
from dr_ugv_sim.diff_drive import disturbance_angle, disturbance_at
from dr_ugv_sim.energy import held_voltage_energy, mean_current, sensor_energy
from dr_ugv_sim.gate import finite_input
from dr_ugv_sim.kinematics import advance_pose, quadrature
from dr_ugv_sim.servo import decays, lag_part, servo_angle, servo_speed

__all__ = ['run_batch']


class _Loops:
    """One wheel's loop in every run: dr_ugv_control.supervisor.LoopSupervisor over the runs, its strategy
    the runs of each strategy as one bank of dr_ugv_control.strategies (the nodes' and the offline run's own
    classes, on arrays)."""

    def __init__(self, scenarios: Sequence[Scenario], wheel: str, T: float):
        c = [design(s.loops[wheel]).controllers for s in scenarios]
        strategy = make_bank([s.strategy for s in scenarios], c)
        self.loop = LoopSupervisor(strategy, np.array([x.N for x in c]), T)

    def step(self, k: int, r: np.ndarray, y: np.ndarray, sampled: np.ndarray) -> np.ndarray:
        """u(k) of every run for references r, wheel speeds y and the runs ``sampled``."""
        return self.loop.step(k, r, np.where(sampled, y, np.nan), sampled)      # NaN: a bank's missing sample


class _Pursuit:
    """dr_ugv_pursuit.pursuit.PurePursuit of every run on one path with one set of settings: its state
    (progress s, next cusp, mode, turn) as arrays, :meth:`update` on the runs sampled now."""

    def __init__(self, scenario: Scenario, B: int):
        self.path, self.p = scenario.path, scenario.pursuit
        self.stops = np.r_[self.path.cusps(), self.path.length]   # PurePursuit's stops: the cusps, the end
        self.n_cusps = len(self.stops) - 1
        self.s = np.full(B, np.nan)                  # NaN: before the first sample
        self.next_cusp = np.zeros(B, dtype=np.int64)
        self.mode = np.full(B, TRACK, dtype=np.int64)
        self.turn = np.ones(B)

    def _stop(self, idx: np.ndarray) -> np.ndarray:
        return self.stops[np.minimum(self.next_cusp[idx], self.n_cusps)]

    def update(self, idx: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Wheel references (m, 2) and goal flags of PurePursuit.update for the runs ``idx`` at ``pose``."""
        p_, q = self.p, pose[:, :2]
        todo = np.arange(len(idx))              # _advance: project, and pass each reached cusp
        while len(todo):
            j = idx[todo]
            first = np.isnan(self.s[j])
            stop = self._stop(j)
            lo = np.where(first, 0.0, self.s[j])
            hi = np.where(first, stop, np.minimum(self.s[j] + p_.search_window, stop))
            self.s[j] = self.path.nearest(q[todo], lo, hi)[1]
            at = self.path.points_at(stop)
            at_cusp = (self.next_cusp[j] < self.n_cusps) & (
                np.hypot(q[todo, 0] - at[:, 0], q[todo, 1] - at[:, 1]) <= p_.cusp_tolerance)
            self.s[j[at_cusp]] = stop[at_cusp]
            self.next_cusp[j[at_cusp]] += 1
            todo = todo[at_cusp]
        s, stop, L = self.s[idx], self._stop(idx), self.path.length
        carrot = self.path.points_at(np.minimum(s + p_.lookahead_dist, stop))
        c, sn = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        dx, dy = carrot[:, 0] - q[:, 0], carrot[:, 1] - q[:, 1]
        x_c, y_c = c * dx + sn * dy, -sn * dx + c * dy
        alpha = np.array([math.atan2(a, b) for a, b in zip(y_c, x_c, strict=True)])   # np's rounds otherwise
        ex, ey = self.path.points[-1, 0] - q[:, 0], self.path.points[-1, 1] - q[:, 1]
        to_end = np.array([math.hypot(a, b) for a, b in zip(ex, ey, strict=True)])  # as the planner's
        mode, turn = next_mode(self.mode[idx], self.turn[idx], alpha,
                               at_goal(L - s, stop == L, to_end, c * ex + sn * ey, p_.goal_tolerance), p_)
        rotate = mode == ROTATE
        v_track = approach_speed(p_.desired_linear_vel, stop - s, p_.approach_velocity_scaling_dist,
                                 p_.min_approach_linear_velocity)
        v = np.where(mode == TRACK, v_track, 0.0)
        spin = rotation_rate(turn, alpha, p_.rotate_to_heading_angular_vel, p_.rotate_gain)
        omega = np.where(mode == TRACK, v_track * curvature(x_c, y_c), np.where(rotate, spin, 0.0))
        w_l, w_r, _ = limit_wheel_speeds(*wheel_speeds(v, omega, p_.wheel_radius, p_.wheel_separation),
                                         p_.wheel_speed_limit)
        self.mode[idx], self.turn[idx] = mode, turn
        return np.stack([w_l, w_r], axis=1), mode == GOAL


def _params(scenarios: Sequence[Scenario], wheel: str, name: str) -> np.ndarray:
    return np.array([getattr(s.servos[wheel], name) for s in scenarios], dtype=float)


class _Servos:
    """Both wheel servos of every run (dr_ugv_sim.servo, .diff_drive): their per-run constants and state
    (speed, the extra pole's state, the commands on their way, energy, periods saturated and in the dead
    zone)."""

    def __init__(self, scenarios: Sequence[Scenario], T: float):
        B = len(scenarios)
        self.T = T
        self.gain, self.tau, self.sat, self.dz, self.res, self.kemf, self.lag = (
            np.stack([_params(scenarios, w, n) for w in WHEELS], axis=1)
            for n in ('gain', 'tau', 'saturation', 'dead_zone', 'resistance', 'back_emf', 'lag'))
        self.delay = np.stack([_params(scenarios, w, 'delay') for w in WHEELS], axis=1).astype(np.int64)
        self.amp = np.array([s.disturbance.amplitude for s in scenarios])[:, None]
        self.omega = np.array([s.disturbance.omega for s in scenarios])[:, None]
        self.moved = np.array([s.disturbance.acts_on == 'output' for s in scenarios])[:, None]
        self.ts, self.wq = quadrature(T)        # as dr_ugv_sim.kinematics.integrate_wheels: (16,) each
        # exp(-t/tc) and expm1(-t/tc) of both poles at T and at the quadrature nodes, once per run
        (self.decay_T, self.em1_T), (self.lag_T, self.lag_em1_T) = decays(T, self.tau), decays(T, self.lag)
        (self.decay_q, self.em1_q), (self.lag_q, self.lag_em1_q) = (
            decays(self.ts[None, None, :], tc[..., None]) for tc in (self.tau, self.lag))    # (B, 2, 16)
        self.speed, self.drive, self.energy = np.zeros((B, 2)), np.zeros((B, 2)), np.zeros((B, 2))
        self.n_sat, self.n_dead = np.zeros((B, 2)), np.zeros((B, 2))
        # the commands on their way: u(k) in slot k mod (largest delay + 1), 0 V before the first
        self.sent = np.zeros((B, 2, int(self.delay.max()) + 1))
        self.k = 0

    def wheels(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The true and the measured wheel speeds at t (the output disturbance on both or on the sensor)."""
        d = disturbance_at(t, self.amp, self.omega)                # (B, 1)
        true = np.where(self.moved, self.speed + d, self.speed)
        return true, np.where(self.moved, true, self.speed + d)

    def step(self, u: np.ndarray, t: float, counting: np.ndarray) -> tuple[np.ndarray, ...]:
        """Command u; hold each run's command of its delay before over [t, t + T): the mean currents, the
        terminal voltages, and the wheels' speeds and angles at the quadrature nodes and their angles at the
        end (the disturbance included), for the pose."""
        T, amp, omega, moved = self.T, self.amp, self.omega, self.moved
        slots = self.sent.shape[2]
        self.sent[:, :, self.k % slots] = u
        u = np.take_along_axis(self.sent, ((self.k - self.delay) % slots)[..., None], axis=2)[..., 0]
        self.k += 1
        v_term, effective = actuate(u, self.sat, self.dz)
        target, start = self.gain * effective, self.speed
        part = lag_part(self.drive, target, self.tau, self.lag)
        self.speed = servo_speed(start, target, part, self.decay_T, self.lag_T)
        self.drive = target + (self.drive - target) * self.lag_T
        increment = servo_angle(start, target, part, self.tau, self.lag, T, self.em1_T, self.lag_em1_T)
        current = mean_current(v_term, increment, T, self.res, self.kemf)
        counting = counting[:, None]
        self.energy += np.where(counting, held_voltage_energy(v_term, increment, T, self.res, self.kemf), 0.0)
        self.n_sat += counting & saturated(u, self.sat)
        self.n_dead += counting & in_dead_zone(u, self.dz)
        start, target, part = start[..., None], target[..., None], part[..., None]
        s_t = servo_speed(start, target, part, self.decay_q, self.lag_q)                         # (B, 2, 16)
        i_t = servo_angle(start, target, part, self.tau[..., None], self.lag[..., None], self.ts, self.em1_q,
                          self.lag_em1_q)
        i_end = increment
        if (amp != 0).any():
            on = (moved & (amp != 0))[..., None]
            s_t = np.where(on, s_t + disturbance_at(t + self.ts, amp[..., None], omega[..., None]), s_t)
            i_t = np.where(on, i_t + disturbance_angle(t, self.ts, amp[..., None], omega[..., None]), i_t)
            i_end = np.where(moved & (amp != 0), increment + disturbance_angle(t, T, amp, omega), increment)
        return current, v_term, s_t, i_t, i_end


def run_batch(scenarios: Sequence[Scenario]) -> list[OfflineRun]:
    """:func:`.offline.run_offline` of each scenario, computed together."""
    # the runs of one strategy side by side: each strategy's bank of loops is then a slice of the arrays
    order = sorted(range(len(scenarios)), key=lambda b: scenarios[b].strategy)
    runs = dict(zip(order, _run_batch([scenarios[b] for b in order]), strict=True))
    return [runs[b] for b in range(len(scenarios))]


def _run_batch(scenarios: Sequence[Scenario]) -> list[OfflineRun]:
    first = scenarios[0]
    shared = [(s.T, s.duration_limit, s.geometry, s.initial_pose, tuple(map(tuple, s.path.points)),
               s.pursuit) for s in scenarios]
    if any(x != shared[0] for x in shared):
        raise ValueError('a batch shares the period, the duration limit, the geometry, the path and the '
                         'pursuit settings')
    B, T = len(scenarios), first.T
    K = int(round(first.duration_limit / T))
    avail = np.stack([s.sensor.pattern().mask(K) for s in scenarios])
    N = np.array([s.N for s in scenarios])
    pursuit, servos = _Pursuit(first, B), _Servos(scenarios, T)
    loops = [_Loops(scenarios, w, T) for w in WHEELS]
    pose = np.array([[first.initial_pose.x, first.initial_pose.y, first.initial_pose.yaw]] * B)
    refs = np.zeros((B, 2))
    taken, lost = np.zeros(B), np.zeros(B)
    first_t, last_t = np.full(B, np.nan), np.zeros(B)
    active, goal = np.ones(B, bool), np.zeros(B, bool)
    length = np.full(B, K)
    rows = np.zeros((K, B, OfflineRun.COLUMNS))
    for k in range(K):
        t = k * T
        true, measured = servos.wheels(t)
        # the gate (dr_ugv_sim.gate); a run that has reached its goal goes on in the arrays, counting nothing
        finite = active & finite_input(pose, measured)
        sampled = finite & avail[:, k]
        taken += sampled
        lost += finite & on_slow_grid(k, N) & ~avail[:, k]
        first_t = np.where(finite & np.isnan(first_t), t, first_t)
        last_t = np.where(finite, t, last_t)
        idx = np.flatnonzero(sampled)
        if len(idx):
            refs[idx], goal[idx] = pursuit.update(idx, pose[idx])
        u = np.stack([loops[j].step(k, refs[:, j], measured[:, j], sampled) for j in range(2)], axis=1)
        current, v_term, s_t, i_t, i_end = servos.step(u, t, active)
        rows[k, :, 0] = t
        rows[k, :, 1:4] = pose
        rows[k, :, 4:6], rows[k, :, 6:8], rows[k, :, 8:10], rows[k, :, 10:12] = true, measured, refs, u
        rows[k, :, 12:14], rows[k, :, 14:16] = current, v_term
        rows[k, :, 16] = sampled
        rows[k, :, 17], rows[k, :, 18] = (loop.loop.running for loop in loops)
        pose = np.stack(advance_pose(pose[:, 0], pose[:, 1], pose[:, 2], (s_t[:, 0], s_t[:, 1]),
                                     (i_t[:, 0], i_t[:, 1]), (i_end[:, 0], i_end[:, 1]), servos.wq,
                                     first.geometry), axis=1)
        length[active & goal] = k + 1
        active &= ~goal
        if not active.any():
            break
    elapsed = np.where(np.isnan(first_t), 0.0, last_t - np.nan_to_num(first_t))
    sensor = sensor_energy(elapsed, taken + lost, np.array([s.sensor.energy_per_sample for s in scenarios]),
                           np.array([s.sensor.idle_power for s in scenarios]))
    return [OfflineRun.from_rows(rows[:length[b], b], bool(goal[b]), servos.energy[b].sum(), sensor[b],
                                 (servos.n_sat[b] * T).sum(), (servos.n_dead[b] * T).sum()) for b in range(B)]
