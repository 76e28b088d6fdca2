"""One wheel servo: the paper's eq. 12 process behind the actuator non-linearities, exact per fast period.

G(s) = W(s)/V(s) = K / (tau s + 1), K = 0.1276 rad/s per V, tau = 0.1235 s (eq. 12). The command u(k) is
clipped to the battery and passed through the friction dead zone
(:class:`dr_ugv_control.actuator.Actuator`) and held over [kT, (k+1)T). Within the period the speed is the
exact first-order trajectory (:class:`FirstOrderSegment`), so w((k+1)T) is the exact ZOH step of eq. 12
(python-control's ``c2d(G, T, 'zoh')`` is the test's reference); the same class runs in the node and the
offline simulator; the wheel angle, its integral, is the second state of the augmented system
[w, theta]' = [-1/tau 0; 1 0][w, theta] + [K/tau; 0] v, whose ZOH solution is closed form.

Armature model for energy: i = (V - k_e w) / R_a with V the terminal voltage (battery-clipped command; the
dead zone is friction, so a stalled motor in the dead zone still draws V / R_a). See :mod:`.energy`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dr_ugv_base.limits import PHYSICAL, SERVO_GAIN, SERVO_TAU_S, check_fields, setting, within
from dr_ugv_control.actuator import Actuator, actuate
from dr_ugv_control.ugv import GAIN, TAU

from .energy import armature_current, held_voltage_energy, mean_current

__all__ = ['ServoParams', 'FirstOrderSegment', 'first_order_speed', 'first_order_angle', 'ServoStep',
           'WheelServo']

BATTERY = 11.1       # 3-cell LiPo, nominal V (sec. 7)
DEAD_ZONE = 0.5      # V, assumption (see ServoParams)
RESISTANCE = 2.2     # ohm, assumption: Pololu 37D 12 V, 12 V / 5.5 A stall current


@dataclass(frozen=True)
class ServoParams:
    """Parameters of one wheel servo (each wheel has its own: real motors differ slightly, sec. 7.2).

    gain K (rad/s per V) and tau (s): eq. 12. saturation (V): the 3-cell LiPo's nominal 11.1 V (sec. 7).
    dead_zone (V): an assumption, the paper gives no figure; 0.5 V is a typical start-up voltage of a
    geared 12 V DC motor. resistance R_a (ohm): an assumption, 12 V over the 5.5 A stall current of a
    Pololu 37D 12 V gearmotor. back_emf k_e (V s/rad, at the wheel): an assumption; ``None`` takes
    k_e = 1/K, the loss-free motor whose steady state w = K (V - dead_zone) leaves only the friction
    current dead_zone / R_a = 0.23 A, close to the 37D's 0.2 A free-run current. The paper gives no
    electrical data. k_e K <= 1 is required (a steady state never generates).
    """

    gain: float = setting(GAIN, 'servo gain K (eq. 12)', SERVO_GAIN, 'rad/s per V', low_open=True)
    tau: float = setting(TAU, 'servo time constant (eq. 12)', SERVO_TAU_S, 's', low_open=True)
    saturation: float = setting(BATTERY, 'battery clip |u| (.inf: off)', (0.0, math.inf), 'V', low_open=True,
                                finite=False)
    dead_zone: float = setting(DEAD_ZONE, 'friction dead zone (0: off)', PHYSICAL, 'V')
    resistance: float = setting(RESISTANCE, 'armature resistance', PHYSICAL, 'ohm', low_open=True)
    back_emf: float | None = None

    def __post_init__(self):
        check_fields(self)
        Actuator(saturation=self.saturation, dead_zone=self.dead_zone)  # ValueError naming either
        if self.back_emf is None:
            object.__setattr__(self, 'back_emf', 1.0 / self.gain)
        k_e = self.back_emf
        if not (within(k_e, PHYSICAL) and k_e * self.gain <= 1 + 1e-12):
            raise ValueError(f'back_emf must be in [0, 1/gain] V s/rad, got {self.back_emf!r}')

    @property
    def actuator(self) -> Actuator:
        """The command-to-motor voltage path: battery clip, then dead zone."""
        return Actuator(saturation=self.saturation, dead_zone=self.dead_zone)


@dataclass(frozen=True)
class FirstOrderSegment:
    """The exact speed of a first-order servo over one period with its input held, t in [0, T] (s).

    w(t) = target + (start - target) exp(-t/tau) (rad/s); target = K v is the steady state of the held
    effective voltage v. Works on scalars and numpy arrays of t.
    """

    start: float
    target: float
    tau: float

    def speed(self, t: float | np.ndarray) -> float | np.ndarray:
        """w(t), rad/s."""
        return first_order_speed(self.start, self.target, np.exp(-np.asarray(t, dtype=float) / self.tau))

    def integral(self, t: float | np.ndarray) -> float | np.ndarray:
        """The angle travelled, integral of w over [0, t] (rad)."""
        t = np.asarray(t, dtype=float)
        return first_order_angle(self.start, self.target, self.tau, t, np.expm1(-t / self.tau))


# The segment's two formulas, given exp(-t/tau) and expm1(-t/tau): on scalars or arrays, so that the batched
# runner, which computes those once per run, uses the same rule.
def first_order_speed(start, target, decay):
    """w(t) = target + (start - target) exp(-t/tau), with ``decay`` = exp(-t/tau)."""
    return target + (start - target) * decay


def first_order_angle(start, target, tau, t, em1):
    """The integral of w over [0, t]: target t - (start - target) tau expm1(-t/tau) (expm1 for precision at
    small t), with ``em1`` = expm1(-t/tau)."""
    return target * t - (start - target) * tau * em1


@dataclass(frozen=True)
class ServoStep:
    """What happened in one fast period [kT, (k+1)T).

    command u (V) as asked; voltage (V) at the terminals (battery-clipped), held over the period;
    effective_voltage (V) after the dead zone, the input of eq. 12; speed (rad/s) and angle (rad) at (k+1)T;
    segment the exact speed over the period; mean_current (A) over the period and current (A) at its end;
    energy (J) drawn in the period (exact, :func:`.energy.held_voltage_energy`); saturated / dead_zone: the
    command was clipped / inside the dead zone.
    """

    command: float
    voltage: float
    effective_voltage: float
    speed: float
    angle: float
    segment: FirstOrderSegment
    mean_current: float
    current: float
    energy: float
    saturated: bool
    dead_zone: bool


class WheelServo:
    """A wheel servo stepped one fast period T (s) at a time.

    Keeps the speed (rad/s) and angle (rad) at kT, the voltage (V) and mean current (A) of the last period,
    the energy drawn so far (J) and the time spent saturated / in the dead zone (s).
    """

    def __init__(self, params: ServoParams, period: float):
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f'period must be finite and > 0 s, got {period!r}')
        self.params = params
        self.period = float(period)
        self._actuator = params.actuator
        self.reset()

    def reset(self, speed: float = 0.0, angle: float = 0.0) -> None:
        """Set the wheel speed (rad/s) and angle (rad); clear energy and the saturation/dead-zone counters."""
        self._speed = float(speed)
        self.angle = float(angle)
        self.energy = 0.0
        self.voltage = 0.0
        self.mean_current = 0.0
        self._saturated = 0
        self._dead = 0

    @property
    def speed(self) -> float:
        """Wheel speed w(kT), rad/s."""
        return self._speed

    @property
    def time_saturated(self) -> float:
        """Time (s) the command has been clipped by the battery."""
        return self._saturated * self.period

    @property
    def time_dead_zone(self) -> float:
        """Time (s) the command has been inside the dead zone."""
        return self._dead * self.period

    def step(self, u: float) -> ServoStep:
        """Hold command u (V) over one period; return the period's record and advance to (k+1)T."""
        if not math.isfinite(u):
            raise ValueError(f'command u must be finite, got {u!r}')
        p = self.params
        voltage, effective = (float(v) for v in actuate(u, p.saturation, p.dead_zone))
        segment = FirstOrderSegment(self.speed, p.gain * effective, p.tau)
        self._speed = float(segment.speed(self.period))
        increment = float(segment.integral(self.period))
        self.angle += increment
        self.voltage = voltage
        self.mean_current = float(mean_current(voltage, increment, self.period, p.resistance, p.back_emf))
        energy = float(held_voltage_energy(voltage, increment, self.period, p.resistance, p.back_emf))
        self.energy += energy
        saturated, dead = bool(self._actuator.saturated(u)), bool(self._actuator.in_dead_zone(u))
        self._saturated += saturated
        self._dead += dead
        current = float(armature_current(voltage, self.speed, p.resistance, p.back_emf))
        return ServoStep(u, voltage, effective, self.speed, self.angle, segment, self.mean_current, current,
                         energy, saturated, dead)
