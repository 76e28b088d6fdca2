"""The simulated robot: two eq. 12 wheel servos and the diff-drive kinematics, stepped one fast period.

:meth:`DiffDriveSim.step` holds both commands over [t_k, t_k+1), advances each :class:`.servo.WheelServo`
exactly and moves the pose along the servos' exact speed trajectories (:func:`.kinematics.integrate_wheels`).
The paper's output disturbance d(t) = 2 sin(0.2 t) (sec. 7.2) enters the measured wheel speed only, as in the
offline simulator (y = plant output + d): the wheels and the pose stay the true ones.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .kinematics import DiffDriveGeometry, Pose2D, integrate_wheels
from .servo import ServoParams, WheelServo

__all__ = ['OutputDisturbance', 'DiffDriveParams', 'WheelState', 'DriveState', 'DiffDriveSim', 'held_command']


@dataclass(frozen=True)
class OutputDisturbance:
    """d(t) = amplitude sin(omega t) (rad/s), added to both measured wheel speeds.

    Off by default; the paper's is amplitude = 2 rad/s, omega = 0.2 rad/s (sec. 7.2).
    """

    amplitude: float = 0.0
    omega: float = 0.2

    def __post_init__(self):
        for name in ('amplitude', 'omega'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'disturbance {name} must be finite, got {getattr(self, name)!r}')

    def __call__(self, t: float) -> float:
        """d(t), rad/s, t in s."""
        return self.amplitude * math.sin(self.omega * t)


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

    @property
    def t(self) -> float:
        return self.k * self.params.period

    def state(self) -> DriveState:
        """The state at t_k."""
        d = self.params.disturbance(self.t)
        return DriveState(self.k, self.t, self.pose, _wheel(self.left, d), _wheel(self.right, d))

    def step(self, u_left: float, u_right: float) -> DriveState:
        """Hold u_left, u_right (V) over [t_k, t_k+1); return the state at t_k+1."""
        step_l, step_r = self.left.step(u_left), self.right.step(u_right)
        self.pose = integrate_wheels(self.pose, self.params.geometry, step_l.segment, step_r.segment,
                                     self.params.period)
        self.k += 1
        return self.state()


def _wheel(servo: WheelServo, d: float) -> WheelState:
    return WheelState(servo.angle, servo.speed, servo.speed + d, servo.voltage, servo.mean_current,
                      servo.energy, servo.time_saturated, servo.time_dead_zone)
