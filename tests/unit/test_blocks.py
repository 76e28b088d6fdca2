import control as ct
import numpy as np
import pytest

from dr_ugv_control.actuator import Actuator
from dr_ugv_control.blocks import DiscreteBlock, DiscreteTF
from dr_ugv_control.synthesis import discrete_tf, pid_discrete, zoh


def coeffs(tf):
    return np.squeeze(tf.num[0][0]), np.squeeze(tf.den[0][0])


def test_pid_discretization_gives_eq13():
    num, den = coeffs(pid_discrete(6, 0.12, 0, 0.1))
    np.testing.assert_allclose(num, [6, -1], atol=1e-12)
    np.testing.assert_allclose(den, [1, -1])


def test_pid_discretization_is_the_velocity_form_difference_equation():
    Kp, Ti, Td, T = 8, 3.2, 0.2, 0.1
    q0, q1, q2 = Kp * (1 + Td / T), -Kp * (1 + 2 * Td / T - T / Ti), Kp * Td / T
    e = np.random.default_rng(1).normal(size=50)
    block = DiscreteBlock(discrete_tf(pid_discrete(Kp, Ti, Td, T)))
    u_prev, ep, epp = 0.0, 0.0, 0.0
    for ek in e:
        u = u_prev + q0 * ek + q1 * ep + q2 * epp
        assert block.step(ek) == pytest.approx(u, abs=1e-9)
        u_prev, epp, ep = u, ep, ek


def test_block_matches_python_control_forced_response():
    sys = ct.tf([0.5, -0.2, 0.1], [1, -1.2, 0.5, -0.1], 0.1)
    u = np.random.default_rng(2).normal(size=40)
    ref = ct.forced_response(sys, np.arange(40) * 0.1, u).outputs
    block = DiscreteBlock(discrete_tf(sys))
    np.testing.assert_allclose([block.step(x) for x in u], ref, atol=1e-12)
    block.reset()
    assert block.free_output() == 0.0


def test_zoh_of_first_order_is_analytic():
    K, tau, T = 0.1276, 0.1235, 0.1
    num, den = coeffs(zoh(ct.tf([K], [tau, 1]), T))
    a = np.exp(-T / tau)
    np.testing.assert_allclose(den, [1, -a], rtol=1e-12)
    np.testing.assert_allclose(num, K * (1 - a), rtol=1e-12)


def test_continuous_and_improper_systems_are_refused():
    with pytest.raises(ValueError, match='discrete'):
        discrete_tf(ct.tf([1], [1, 1]))
    with pytest.raises(ValueError, match='improper'):
        DiscreteTF((1.0, 2.0, 3.0), (1.0, 0.5), 0.1)
    with pytest.raises(ValueError, match='dt > 0'):
        DiscreteTF((1.0,), (1.0, 0.5), 0.0)


def test_actuator_saturates_then_removes_the_dead_zone():
    act = Actuator(saturation=11.1, dead_zone=0.5)
    assert act(0.4) == 0.0 and act(-0.5) == 0.0
    assert act(2.0) == pytest.approx(1.5)
    assert act(-20.0) == pytest.approx(-10.6)
    assert act.saturated(11.2) and not act.saturated(11.0)
    with pytest.raises(ValueError, match='dead_zone'):
        Actuator(saturation=1.0, dead_zone=2.0)


def test_a_static_gain_is_a_block_without_state():
    block = DiscreteBlock(DiscreteTF((2.5,), (1.0,), 0.1))
    assert block.A.shape == (0, 0) and [block.step(u) for u in (1.0, -2.0)] == [2.5, -5.0]
