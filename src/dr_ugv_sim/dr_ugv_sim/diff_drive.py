"""The simulated robot: two eq. 12 wheel servos and the diff-drive kinematics, stepped one fast period.

:meth:`DiffDriveSim.step` holds both commands over [t_k, t_k+1), advances each :class:`.servo.WheelServo`
exactly and moves the pose along the servos' exact speed trajectories (:func:`.kinematics.integrate_wheels`).
The paper's output disturbance d(t) = 2 sin(0.2 t) (sec. 7.2, Fig. 15) is added to the servo output, as
in the offline loop simulator (y = plant output + d): by default (``acts_on='output'``) it is a real motion
of the wheel (a load, the terrain), so the measured speed, the wheel angle and the pose all carry it and a
controller that rejects it keeps the robot on its path; with ``acts_on='measurement'`` it is a sensor error
only and the wheels and the pose stay the servo's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dr_ugv_base.limits import FREQUENCY_RAD_S, WHEEL_SPEED_RAD_S, check_fields, setting

from .kinematics import DiffDriveGeometry, Pose2D, integrate_wheels
from .servo import ServoParams, ServoSegment, WheelServo

__all__ = ['OutputDisturbance', 'disturbance_at', 'disturbance_angle',
           'DiffDriveParams', 'WheelState', 'DriveState', 'DiffDriveSim', 'held_command']


@dataclass(frozen=True)
class OutputDisturbance:
    """d(t) = amplitude sin(omega t) (rad/s) on both wheel speeds; ``acts_on``: ``output`` or ``measurement``.

    Off by default; the paper's is amplitude = 2 rad/s, omega = 0.2 rad/s (sec. 7.2).
    """

    amplitude: float = setting(0.0, 'output disturbance on the measured wheel speeds (paper: 2)',
                               WHEEL_SPEED_RAD_S, 'rad/s')
    omega: float = setting(0.2, 'its angular frequency (paper: 0.2)', FREQUENCY_RAD_S, 'rad/s')
    acts_on: str = setting('output', 'output: the wheels move with it (a load); measurement: a sensor error '
                           'only', choices=('output', 'measurement'))

    def __post_init__(self):
        check_fields(self)
        if self.acts_on not in ('output', 'measurement'):
            raise ValueError(f"acts_on must be 'output' or 'measurement', got {self.acts_on!r}")

    def __call__(self, t: float) -> float:
        """d(t), rad/s, t in s."""
        return float(disturbance_at(t, self.amplitude, self.omega))

    def integral(self, t0: float, t: np.ndarray) -> np.ndarray:
        """The angle d adds over [t0, t0 + t] (rad)."""
        return disturbance_angle(t0, t, self.amplitude, self.omega)


# d(t) and its integral on scalars or arrays (of runs: the batched runner's), one definition.
def disturbance_at(t, amplitude, omega):
    """A sin(omega t) (rad/s)."""
    return amplitude * np.sin(omega * t)


def disturbance_angle(t0, t, amplitude, omega):
    """The integral of A sin(omega tau) over [t0, t0 + t] (rad); 0 for omega = 0."""
    still = omega == 0
    return np.where(still, 0.0, amplitude / (omega + still) * (np.cos(omega * t0) - np.cos(omega * (t0 + t))))


@dataclass(frozen=True)
class DisturbedSegment:
    """A servo's exact speed over one period plus the output disturbance, from t0 (s) on."""

    segment: ServoSegment
    disturbance: OutputDisturbance
    t0: float

    def speed(self, t: np.ndarray) -> np.ndarray:
        return self.segment.speed(t) + disturbance_at(self.t0 + np.asarray(t, dtype=float),
                                                      self.disturbance.amplitude, self.disturbance.omega)

    def integral(self, t: np.ndarray) -> np.ndarray:
        return self.segment.integral(t) + self.disturbance.integral(self.t0, t)


@dataclass(frozen=True)
class DiffDriveParams:
    """period T (s, 0.1 as eq. 13), one :class:`.servo.ServoParams` per wheel, geometry, initial pose,
    disturbance, and command_timeout (s): commands older than this are replaced by 0 V (0 disables), see
    :func:`held_command`."""

    period: float = 0.1
    left: ServoParams = field(default_factory=ServoParams)
    right: ServoParams = field(default_factory=ServoParams)
    geometry: DiffDriveGeometry = field(default_factory=DiffDriveGeometry)
    initial_pose: Pose2D = field(default_factory=Pose2D)
    disturbance: OutputDisturbance = field(default_factory=OutputDisturbance)
    command_timeout: float = 0.0

    def __post_init__(self):
        if not (math.isfinite(self.period) and self.period > 0):
            raise ValueError(f'period must be finite and > 0 s, got {self.period!r}')
        if not (math.isfinite(self.command_timeout) and self.command_timeout >= 0):
            raise ValueError(f'command_timeout must be finite and >= 0 s, got {self.command_timeout!r}')


def held_command(command: float, command_time: float | None, now: float, timeout: float) -> float:
    """The voltage (V) to hold at ``now`` (s): the last ``command``, or 0 V when none has arrived
    (``command_time`` None) or, with ``timeout`` > 0 (s), when it is older than ``timeout``."""
    if command_time is None or (timeout > 0 and now - command_time > timeout):
        return 0.0
    return command


@dataclass(frozen=True)
class WheelState:
    """One wheel at t_k: angle (rad), true speed and measured speed = speed + d(t_k) (rad/s); voltage (V)
    and mean current (A) of the period that ended at t_k; energy (J), time saturated and in the dead zone
    (s) so far."""

    angle: float
    speed: float
    measured_speed: float
    voltage: float
    current: float
    energy: float
    time_saturated: float
    time_dead_zone: float


@dataclass(frozen=True)
class DriveState:
    """The robot at t_k = k T (s): true pose in ``odom``, and both wheels."""

    k: int
    t: float
    pose: Pose2D
    left: WheelState
    right: WheelState


class DiffDriveSim:
    """Two wheel servos and the kinematics, one fast period per :meth:`step`."""

    def __init__(self, params: DiffDriveParams):
        self.params = params
        self.left = WheelServo(params.left, params.period)
        self.right = WheelServo(params.right, params.period)
        self.reset()

    def reset(self) -> None:
        """Back to k = 0: the initial pose, wheels at rest, counters cleared."""
        self.k = 0
        self.pose = self.params.initial_pose
        self.left.reset()
        self.right.reset()
        self._pushed = 0.0   # the angle an output disturbance has added to each wheel (rad)

    @property
    def t(self) -> float:
        return self.k * self.params.period

    def state(self) -> DriveState:
        """The state at t_k."""
        d = self.params.disturbance(self.t)
        moved = self.params.disturbance.acts_on == 'output'
        return DriveState(self.k, self.t, self.pose, _wheel(self.left, d, moved, self._pushed),
                          _wheel(self.right, d, moved, self._pushed))

    def step(self, u_left: float, u_right: float) -> DriveState:
        """Hold u_left, u_right (V) over [t_k, t_k+1); return the state at t_k+1."""
        step_l, step_r = self.left.step(u_left), self.right.step(u_right)
        left, right = step_l.segment, step_r.segment
        dist, T = self.params.disturbance, self.params.period
        if dist.acts_on == 'output' and dist.amplitude:
            left, right = DisturbedSegment(left, dist, self.t), DisturbedSegment(right, dist, self.t)
            self._pushed += float(dist.integral(self.t, T))
        self.pose = integrate_wheels(self.pose, self.params.geometry, left, right, T)
        self.k += 1
        return self.state()


def _wheel(servo: WheelServo, d: float, moved: bool, pushed: float) -> WheelState:
    """The wheel at t_k; an output disturbance moves the wheel (speed and angle), else only the sensor."""
    speed = servo.speed + d if moved else servo.speed
    angle = servo.angle + pushed if moved else servo.angle
    return WheelState(angle, speed, speed if moved else speed + d, servo.voltage, servo.mean_current,
                      servo.energy, servo.time_saturated, servo.time_dead_zone)
