"""Energy bookkeeping shared by the simulator and the bag analysis (paper sec. 7.2: sensor vs motor energy).

Pure functions on scalars or numpy arrays (element-wise), SI units: V, A, rad, s, W, J.

Motor: the armature is the quasi-static DC-motor model i = (V - k_e w) / R_a (inductance neglected: the
electrical time constant L/R_a is milliseconds, far below the servo's tau = 0.1235 s of eq. 12). With the
terminal voltage V held over a period of length dt (ZOH), the energy drawn in the period is exactly

    E = integral V i dt = V (V dt - k_e dtheta) / R_a,

where dtheta = integral w dt is the wheel-angle increment over the period: no quadrature error, whatever the
speed trajectory inside the period, as long as dtheta is exact (the simulator's is). Energy is net: negative
contributions are regenerated (the motor driven above its back-EMF by the robot's inertia).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['armature_current', 'mean_current', 'held_voltage_energy', 'trapezoid_energy', 'sensor_energy',
           'EnergyTotals']

ArrayLike = float | np.ndarray


def armature_current(voltage: ArrayLike, speed: ArrayLike, resistance: float, back_emf: float) -> ArrayLike:
    """Instantaneous armature current i = (V - k_e w) / R_a (A).

    V in V, w in rad/s, R_a in ohm, k_e in V s/rad.
    """
    return (np.asarray(voltage, dtype=float) - back_emf * np.asarray(speed, dtype=float)) / resistance


def mean_current(voltage: ArrayLike, angle_increment: ArrayLike, duration: ArrayLike, resistance: float,
                 back_emf: float) -> ArrayLike:
    """Exact mean current over a period with V held (A): (V dt - k_e dtheta) / (R_a dt).

    ``angle_increment`` is the wheel-angle increment dtheta (rad) over the period, ``duration`` dt (s) > 0.
    """
    dt = np.asarray(duration, dtype=float)
    return (np.asarray(voltage, dtype=float) * dt - back_emf * np.asarray(angle_increment, dtype=float)) / (
        resistance * dt)


def held_voltage_energy(voltage: ArrayLike, angle_increment: ArrayLike, duration: ArrayLike,
                        resistance: float, back_emf: float) -> ArrayLike:
    """Exact electrical energy per period with V held (J): V (V dt - k_e dtheta) / R_a, element-wise.

    For a recorded run: ``voltage`` V_k applied over [t_k, t_k+1), ``angle_increment`` = diff(wheel angle),
    ``duration`` = diff(t). Sum the result for the total.
    """
    dt = np.asarray(duration, dtype=float)
    current = mean_current(voltage, angle_increment, dt, resistance, back_emf)
    return np.asarray(voltage, dtype=float) * current * dt


def trapezoid_energy(t: np.ndarray, voltage: np.ndarray, current: np.ndarray) -> float:
    """Integral of V i over t by the trapezoid rule (J), for measured V(t_j), i(t_j) (e.g. a power logger).

    Exact only for piecewise-linear power; with a ZOH voltage it smears each voltage step over one sample
    interval, so use :func:`held_voltage_energy` for simulated or commanded data.
    """
    t, v, i = (np.asarray(a, dtype=float) for a in (t, voltage, current))
    if not t.shape == v.shape == i.shape or t.ndim != 1:
        raise ValueError(f't, voltage and current must be 1-D arrays of one length, got '
                         f'{t.shape}, {v.shape}, {i.shape}')
    if np.any(np.diff(t) <= 0):
        raise ValueError('t must be strictly increasing')
    p = v * i
    return float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t)))


def sensor_energy(elapsed: ArrayLike, measurements: ArrayLike, energy_per_measurement: float,
                  idle_power: float) -> ArrayLike:
    """Sensor energy (J) = idle_power (W) * elapsed (s) + measurements * energy_per_measurement (J).

    ``energy_per_measurement`` is the energy of one measurement above the idle draw.
    """
    return idle_power * np.asarray(elapsed, dtype=float) + energy_per_measurement * np.asarray(measurements)


@dataclass(frozen=True)
class EnergyTotals:
    """Energy of one run (J): the two motors' net electrical energy and the position sensor's."""

    motor_left: float
    motor_right: float
    sensor: float

    @property
    def motors(self) -> float:
        return self.motor_left + self.motor_right

    @property
    def total(self) -> float:
        return self.motors + self.sensor
