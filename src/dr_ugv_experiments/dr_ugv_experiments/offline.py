"""A scenario run without ROS: the same core objects as the node graph, in the lockstep order.

Per fast period k: the simulator's state at t_k; the gate decides on sample k; on a sample the
planner runs pure pursuit and the references change (they are held otherwise); each wheel loop
(its strategy under the node's stale-sample rule) computes u(k) from its reference and the gated wheel
speed (``None`` between samples);
the simulator holds u(k) over [t_k, t_k+1). This is what the ROS graph computes period by period,
so it is the reference the lockstep tests compare the nodes with.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dr_ugv_control.strategies import make_strategy
from dr_ugv_control.supervisor import LoopSupervisor
from dr_ugv_control.synthesis import design
from dr_ugv_experiments.scenario import Scenario
from dr_ugv_pursuit.pursuit import PurePursuit
from dr_ugv_ros.interfaces import WHEELS
from dr_ugv_sim.diff_drive import DiffDriveParams, DiffDriveSim
from dr_ugv_sim.gate import SensorGate

__all__ = ['OfflineRun', 'run_offline']


@dataclass(frozen=True)
class OfflineRun:
    """Per-period signals (index k, time t_k = k T); wheel arrays have a column per wheel (left, right)."""

    t: np.ndarray
    pose: np.ndarray            # (K, 3): x, y, yaw at t_k
    speed: np.ndarray           # true wheel speeds at t_k (rad/s)
    measured: np.ndarray        # measured wheel speeds (with the disturbance)
    reference: np.ndarray       # wheel-speed references in force at t_k
    command: np.ndarray         # u(k) (V)
    current: np.ndarray         # mean armature current over [t_k, t_k+1) (A)
    voltage: np.ndarray         # voltage applied over [t_k, t_k+1) (V)
    sampled: np.ndarray         # the gate passed sample k
    running: np.ndarray         # each wheel's loop ran at k (false: stopped by the stale-sample rule, 0 V)
    goal_reached: bool
    motor_energy: float         # J, both wheels
    sensor_energy: float        # J
    time_saturated: float       # s, both wheels
    time_dead_zone: float       # s, both wheels

    COLUMNS = 19    # of a row of :meth:`from_rows`: t, pose (3), then the pairs, sampled, running (2)

    def watchdog(self) -> tuple[int, float]:
        """What the stale-sample rule did: its stops (both wheels), and the share of the wheel-periods after
        each wheel's first start that it held at 0 V."""
        started = np.maximum.accumulate(self.running, axis=0)
        stops = int((self.running[:-1] & ~self.running[1:]).sum())
        n = int(started.sum())
        return stops, float((started & ~self.running).sum() / n) if n else 0.0

    @classmethod
    def from_rows(cls, a: np.ndarray, goal: bool, motor: float, sensor: float, saturated: float,
                  dead: float) -> OfflineRun:
        """The run from its rows, one per period: t, x, y, yaw, then the left and right values of speed,
        measured, reference, command, current and voltage, then sampled and both wheels' running."""
        return cls(a[:, 0], a[:, 1:4], a[:, 4:6], a[:, 6:8], a[:, 8:10], a[:, 10:12], a[:, 12:14],
                   a[:, 14:16], a[:, 16].astype(bool), a[:, 17:19].astype(bool), goal, float(motor),
                   float(sensor), float(saturated), float(dead))


def run_offline(scenario: Scenario) -> OfflineRun:
    """Run ``scenario`` until the planner reaches the goal or the duration limit."""
    sim = DiffDriveSim(DiffDriveParams(period=scenario.T, left=scenario.servos['left'],
                                       right=scenario.servos['right'], geometry=scenario.geometry,
                                       initial_pose=scenario.initial_pose, disturbance=scenario.disturbance))
    gate = SensorGate(scenario.sensor)
    planner = PurePursuit(scenario.path, scenario.pursuit)
    # each wheel's loop as its node runs it: the strategy under the stale-sample rule
    wheels = [LoopSupervisor(make_strategy(scenario.strategy, design(scenario.loops[w]).controllers),
                             scenario.N, scenario.T) for w in WHEELS]
    K = int(round(scenario.duration_limit / scenario.T))
    rows: list[tuple] = []
    refs = (0.0, 0.0)
    goal = False
    state = sim.state()
    for k in range(K):
        measured = (state.left.measured_speed, state.right.measured_speed)
        pose = (state.pose.x, state.pose.y, state.pose.yaw)
        sampled = gate.offer(state.t, pose + measured).passed
        if sampled:
            cmd = planner.update(*pose)
            refs, goal = (cmd.wheel_left, cmd.wheel_right), cmd.goal_reached
        u = tuple(loop.step(k, r, m if sampled else None, sampled)
                  for loop, r, m in zip(wheels, refs, measured, strict=True))
        nxt = sim.step(*u)
        rows.append((state.t, *pose, state.left.speed, state.right.speed, *measured, *refs, *u,
                     nxt.left.current, nxt.right.current, nxt.left.voltage, nxt.right.voltage, sampled,
                     *(loop.running for loop in wheels)))
        state = nxt
        if goal:
            break
    a = np.array(rows, dtype=float)
    return OfflineRun.from_rows(a, goal, state.left.energy + state.right.energy, gate.energy,
                                state.left.time_saturated + state.right.time_saturated,
                                state.left.time_dead_zone + state.right.time_dead_zone)
