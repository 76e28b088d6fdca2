"""Energy functions against hand arithmetic and against quadrature of the exact current trajectory."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from dr_ugv_sim.energy import (
    EnergyTotals,
    armature_current,
    held_voltage_energy,
    mean_current,
    sensor_energy,
    trapezoid_energy,
)
from dr_ugv_sim.servo import ServoParams, WheelServo

R, KE = 2.0, 5.0


def test_armature_current_by_hand():
    assert armature_current(10.0, 1.0, R, KE) == pytest.approx(2.5)
    i = armature_current(np.array([0.0, 4.0]), np.array([0.4, 0.0]), R, KE)
    np.testing.assert_allclose(i, [-1.0, 2.0])


def test_held_voltage_energy_by_hand():
    # 6 V for 0.1 s while the wheel turns 0.05 rad: 6 (0.6 - 0.25) / 2 = 1.05 J; mean current 1.75 A.
    assert held_voltage_energy(6.0, 0.05, 0.1, R, KE) == pytest.approx(1.05, abs=1e-15)
    assert mean_current(6.0, 0.05, 0.1, R, KE) == pytest.approx(1.75, abs=1e-15)
    v, dtheta, dt = np.array([6.0, -3.0, 0.0]), np.array([0.05, -0.02, 0.3]), np.array([0.1, 0.2, 0.1])
    e = held_voltage_energy(v, dtheta, dt, R, KE)
    np.testing.assert_allclose(e, [1.05, -3 * (-0.6 + 0.1) / 2, 0.0], atol=1e-15)


def test_held_voltage_energy_is_exact_for_a_first_order_wheel():
    w0, w_ss, tau, v, dt = 0.2, 1.4, 0.1235, 11.0, 0.1
    speed = lambda t: w_ss + (w0 - w_ss) * math.exp(-t / tau)  # noqa: E731
    dtheta = quad(speed, 0, dt, epsabs=1e-15)[0]
    reference = quad(lambda t: v * (v - KE * speed(t)) / R, 0, dt, epsabs=1e-14)[0]
    assert held_voltage_energy(v, dtheta, dt, R, KE) == pytest.approx(reference, abs=1e-13)


def test_bag_style_energy_from_recorded_angles_equals_the_simulator():
    params, T = ServoParams(), 0.1
    servo = WheelServo(params, T)
    u = np.repeat([9.0, 3.0, -4.0, 0.2, 20.0], [10, 10, 10, 5, 5])
    angles, volts = [servo.angle], []
    for uk in u:
        s = servo.step(uk)
        angles.append(s.angle)
        volts.append(s.voltage)
    e = held_voltage_energy(np.array(volts), np.diff(angles), np.full(len(u), T), params.resistance,
                            params.back_emf)
    assert e.sum() == pytest.approx(servo.energy, abs=1e-12)
    assert np.any(e[10:20] < 0)  # slowing down from 9 V to 3 V regenerates: net energy is signed


def test_trapezoid_by_hand_and_exact_for_linear_power():
    t = np.array([0.0, 1.0, 3.0])
    assert trapezoid_energy(t, np.array([2.0, 2.0, 4.0]), np.array([1.0, 3.0, 1.0])) == pytest.approx(
        (2 + 6) / 2 * 1 + (6 + 4) / 2 * 2)
    tt = np.linspace(0, 2, 7)
    assert trapezoid_energy(tt, np.ones(7), 3 + 2 * tt) == pytest.approx(3 * 2 + 2 * 2, abs=1e-14)


def test_trapezoid_rejects_bad_arrays():
    with pytest.raises(ValueError, match='one length'):
        trapezoid_energy(np.arange(3.0), np.ones(3), np.ones(4))
    with pytest.raises(ValueError, match='increasing'):
        trapezoid_energy(np.array([0.0, 1.0, 1.0]), np.ones(3), np.ones(3))


def test_sensor_energy_by_hand_and_on_arrays():
    assert sensor_energy(10.0, 34, 3.9e-3, 0.01) == pytest.approx(0.1 + 0.1326)
    np.testing.assert_allclose(sensor_energy(np.array([0.0, 0.3, 0.6]), np.array([1, 2, 3]), 0.5, 2.0),
                               [0.5, 1.6, 2.7])


def test_totals():
    totals = EnergyTotals(motor_left=3.0, motor_right=4.5, sensor=0.25)
    assert (totals.motors, totals.total) == (7.5, 7.75)
