"""One wheel servo: the paper's eq. 12 process behind the actuator non-linearities, exact per fast period.

G(s) = W(s)/V(s) = K / (tau s + 1), K = 0.1276 rad/s per V, tau = 0.1235 s (eq. 12). The command u(k) is
clipped to the battery and passed through the friction dead zone
(:class:`dr_ugv_control.actuator.Actuator`) and held over [kT, (k+1)T). Within the period the speed is the
exact first-order trajectory (:class:`ServoSegment`), so w((k+1)T) is the exact ZOH step of eq. 12
(python-control's ``c2d(G, T, 'zoh')`` is the test's reference); the same class runs in the node and the
offline simulator; the wheel angle, its integral, is the second state of the augmented system
[w, theta]' = [-1/tau 0; 1 0][w, theta] + [K/tau; 0] v, whose ZOH solution is closed form.

What a real drive has and eq. 12 lacks (the study's unmodelled dynamics, the paper's Example 2): a
transport delay of ``delay`` fast periods (the motor gets the command of ``delay`` periods before: a bus,
a driver's buffer) and an extra, faster pole of time constant ``lag`` in front of eq. 12 (the driver's
and the armature's lag), G_real(s) = K e^{-delay T s} / ((lag s + 1)(tau s + 1)). Both are off by default;
the speed over a period is then the sum of two exponentials, still exact.

Armature model for energy: i = (V - k_e w) / R_a with V the terminal voltage (battery-clipped command; the
dead zone is friction, so a stalled motor in the dead zone still draws V / R_a). See :mod:`.energy`. The
extra pole is not in it: the energy is that of the held terminal voltage and the wheel's travel.
"""
from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from dr_ugv_base.limits import PHYSICAL, SERVO_DELAY, SERVO_GAIN, SERVO_TAU_S, check_fields, setting, within
from dr_ugv_control.actuator import Actuator, actuate
from dr_ugv_control.ugv import GAIN, TAU

from .energy import armature_current, held_voltage_energy, mean_current

__all__ = ['ServoParams', 'ServoSegment', 'decays', 'lag_part', 'servo_speed', 'servo_angle', 'ServoStep',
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
    electrical data. k_e K <= 1 is required (a steady state never generates). lag (s) and delay (fast
    periods): the unmodelled extra pole and transport delay (module doc), 0 by default; the extra pole
    must be at least twice as fast as eq. 12's (lag <= tau / 2: it is the fast one, and the two poles stay
    apart enough for the two-exponential form to keep its precision).
    """

    gain: float = setting(GAIN, 'servo gain K (eq. 12)', SERVO_GAIN, 'rad/s per V', low_open=True)
    tau: float = setting(TAU, 'servo time constant (eq. 12)', SERVO_TAU_S, 's', low_open=True)
    saturation: float = setting(BATTERY, 'battery clip |u| (.inf: off)', (0.0, math.inf), 'V', low_open=True,
                                finite=False)
    dead_zone: float = setting(DEAD_ZONE, 'friction dead zone (0: off)', PHYSICAL, 'V')
    resistance: float = setting(RESISTANCE, 'armature resistance', PHYSICAL, 'ohm', low_open=True)
    back_emf: float | None = None
    lag: float = setting(0.0, 'unmodelled extra pole in front of eq. 12, time constant (0: none; <= tau/2)',
                         (0.0, SERVO_TAU_S[1] / 2), 's')
    delay: int = setting(0, 'transport delay: the motor gets the command of this many periods before',
                         SERVO_DELAY, 'periods')

    def __post_init__(self):
        check_fields(self)
        if self.lag > self.tau / 2:
            raise ValueError(f'lag must be in [0, tau/2 = {self.tau / 2:g}] s (the extra pole is the fast '
                             f'one), got {self.lag!r}')
        if isinstance(self.delay, bool) or not isinstance(self.delay, int | np.integer):
            raise ValueError(f'delay must be a whole number of periods, got {self.delay!r}')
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
class ServoSegment:
    """The exact speed of a servo over one period with its input held, t in [0, T] (s).

    w(t) = target + A exp(-t/lag) + (start - target - A) exp(-t/tau) (rad/s): target = K v is the steady
    state of the held effective voltage v, A (:func:`lag_part`) the extra pole's share. Without the extra
    pole (lag = 0, A = 0) it is the first-order w(t) = target + (start - target) exp(-t/tau). Works on
    scalars and numpy arrays of t.
    """

    start: float
    target: float
    tau: float
    lag: float = 0.0
    part: float = 0.0

    def speed(self, t: float | np.ndarray) -> float | np.ndarray:
        """w(t), rad/s."""
        t = _time(t)
        return servo_speed(self.start, self.target, self.part, decays(t, self.tau)[0], decays(t, self.lag)[0])

    def integral(self, t: float | np.ndarray) -> float | np.ndarray:
        """The angle travelled, integral of w over [0, t] (rad)."""
        t = _time(t)
        return servo_angle(self.start, self.target, self.part, self.tau, self.lag, t, decays(t, self.tau)[1],
                           decays(t, self.lag)[1])


def _time(t):
    """A float stays one (its decays are cached), anything else is an array of floats."""
    return t if isinstance(t, float) else np.asarray(t, dtype=float)


# The segment's formulas, on scalars or arrays, so that the batched runner, which computes the decays once
# per run, uses the same rule. Without the extra pole (lag = 0, part = 0) they reduce, bit for bit, to the
# first-order target + (start - target) exp(-t/tau) and its integral.
def decays(t, time_constant):
    """exp(-t/tc) and expm1(-t/tc); 0 and -1 where tc = 0 (no such pole). The same numpy rule on scalars
    and arrays (the batched runner's and the single run's figures are equal bit for bit); a scalar pair,
    mostly (T, tau) period after period, is computed once."""
    if isinstance(t, float) and isinstance(time_constant, float):
        return _scalar_decays(t, time_constant)
    return _decays(t, time_constant)


@functools.lru_cache(maxsize=1024)
def _scalar_decays(t: float, time_constant: float):
    return _decays(t, time_constant)


def _decays(t, time_constant):
    t, tc = np.asarray(t, dtype=float), np.asarray(time_constant, dtype=float)
    x = np.where(tc > 0, -t / np.where(tc > 0, tc, 1.0), -np.inf)
    return np.exp(x), np.expm1(x)


def lag_part(drive, target, tau, lag):
    """A = (drive - target) lag / (lag - tau): the extra pole's share of w(t), where drive = K v_f(0) is the
    speed the lag's output (the voltage reaching eq. 12) asks for at t = 0; 0 for lag = 0."""
    return (drive - target) * lag / (lag - tau)


def servo_speed(start, target, part, decay, decay_lag):
    """w(t) = target + part exp(-t/lag) + (start - target - part) exp(-t/tau), given the two decays."""
    return target + part * decay_lag + (start - target - part) * decay


def servo_angle(start, target, part, tau, lag, t, em1, em1_lag):
    """The integral of w over [0, t]: target t - part lag expm1(-t/lag) - (start - target - part) tau
    expm1(-t/tau) (expm1 for precision at small t), given the two expm1s."""
    return target * t - part * lag * em1_lag - (start - target - part) * tau * em1


@dataclass(frozen=True)
class ServoStep:
    """What happened in one fast period [kT, (k+1)T).

    command u (V) acting in the period (asked ``delay`` periods before); voltage (V) at the terminals
    (battery-clipped), held over the period;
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
    segment: ServoSegment
    mean_current: float
    current: float
    energy: float
    saturated: bool
    dead_zone: bool


class WheelServo:
    """A wheel servo stepped one fast period T (s) at a time.

    Keeps the speed (rad/s) and angle (rad) at kT, the voltage (V) and mean current (A) of the last period,
    the energy drawn so far (J) and the time spent saturated / in the dead zone (s); with the unmodelled
    dynamics, the commands still on their way (0 V at first) and the extra pole's state.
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
        self._queue = deque([0.0] * self.params.delay)
        self._drive = 0.0     # K v_f: the speed the extra pole's output asks for (rad/s)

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
        """Command u (V); hold the command of ``delay`` periods before over one period (u itself without a
        delay); return the period's record and advance to (k+1)T."""
        if not math.isfinite(u):
            raise ValueError(f'command u must be finite, got {u!r}')
        p = self.params
        self._queue.append(u)
        u = self._queue.popleft()
        voltage, effective = (float(v) for v in actuate(u, p.saturation, p.dead_zone))
        target = p.gain * effective
        segment = ServoSegment(self.speed, target, p.tau, p.lag, float(lag_part(self._drive, target, p.tau,
                                                                                 p.lag)))
        self._speed = float(segment.speed(self.period))
        self._drive = float(target + (self._drive - target) * decays(self.period, p.lag)[0])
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
