import math

import control as ct
import numpy as np
import pytest

from dr_ugv_control.loopfile import parse_loop
from dr_ugv_control.synthesis import SynthesisError, _checked_design, design, pid_discrete, resample_zoh, zoh

from conftest import EX1_MODEL, EX2_MODEL, UGV


def coeffs(tf):
    return np.squeeze(tf.num[0][0]), np.squeeze(tf.den[0][0])


def test_ugv_mbdr_reproduces_eq14_and_eq15(ugv):
    d = design(ugv)
    # Each coefficient, rounded to the digits the paper prints, is the printed one.
    for tf, printed in ((d.G1, (['1', '-0.23', '0.014'], ['1', '-1.08', '0.08'])),
                        (d.G2, (['6.576', '-5.78', '1.27'], ['1', '-0.976', '0.24']))):
        for actual, text in zip(np.concatenate(coeffs(tf)), printed[0] + printed[1], strict=True):
            decimals = len(text.partition('.')[2])
            assert round(float(actual), decimals) == float(text)
    assert d.G1.dt == pytest.approx(0.3) and d.G2.dt == pytest.approx(0.1)


def evaluate(tf, z):
    return np.array([complex(tf(zi)) for zi in z])


Z = np.exp(1j * np.array([0.3, 1.1, 2.0, 2.9])) * 0.97


def test_g1_is_one_over_one_minus_m_nt(ugv):
    d = design(ugv)
    np.testing.assert_allclose(evaluate(d.G1, Z) * (1 - evaluate(d.MNT, Z)), 1, atol=1e-9)


def test_continuous_m_matches_python_control_feedback(ugv):
    d = design(ugv)
    GR = ct.tf([6 * 0.12, 6], [0.12, 0])
    M = ct.feedback(GR * ct.tf([0.1276], [0.1235, 1]), 1)
    np.testing.assert_allclose(evaluate(d.MNT, Z), evaluate(zoh(M, 0.3), Z), rtol=1e-9)
    np.testing.assert_allclose(evaluate(d.G2, Z), evaluate(d.MT / d.model_T, Z), rtol=1e-9)


def test_ripple_free_g2_is_the_fast_loop_sensitivity_times_controller():
    d = design(parse_loop({**UGV, 'mbdr': {'variant': 'ripple-free'}}))
    ref = ct.feedback(d.GR, d.model_T)
    np.testing.assert_allclose(evaluate(d.G2, Z), evaluate(ref, Z), rtol=1e-9)


@pytest.mark.parametrize('N', [2, 3, 5])
def test_log_and_hold_resampling_agree_with_zoh_of_the_continuous_system(N):
    G = ct.tf([1.5], EX1_MODEL['den'])
    GT, GNT = zoh(G, 0.1), zoh(G, 0.1 * N)
    for method in ('log', 'hold'):
        np.testing.assert_allclose(evaluate(resample_zoh(GT, N, method), Z), evaluate(GNT, Z), rtol=1e-9)


def test_log_resampling_is_refused_where_no_logarithm_exists():
    delay = ct.tf([0.13], [1, -0.92, 0, 0, 0], 1)
    with pytest.raises(SynthesisError, match='no real matrix logarithm'):
        resample_zoh(delay, 4, 'log')
    held = resample_zoh(delay, 4, 'hold')
    step = ct.forced_response(delay, np.arange(40), np.ones(40)).outputs[::4]
    held_step = ct.forced_response(held, np.arange(10) * 4, np.ones(10)).outputs
    np.testing.assert_allclose(held_step, step, atol=1e-12)


def test_example2_discrete_design(ex2):
    d = design(parse_loop(ex2))
    ref = ct.feedback(ct.tf([3.5, -3], [1, -1], 1) * ct.tf(EX2_MODEL['num'], EX2_MODEL['den'], 1), 1)
    np.testing.assert_allclose(evaluate(d.MT, Z), evaluate(ref, Z), rtol=1e-9)
    np.testing.assert_allclose(np.sort(np.abs(d.MT.poles())), [0.537, 0.838], atol=1e-3)  # the fast loop
    assert d.G1.dt == 4


def test_model_matching_g2_with_a_non_minimum_phase_model_is_refused_for_mbdr_only():
    spec = parse_loop({'T': 0.1, 'N': 2, 'plant': {'num': [-1, 1], 'den': [1, 3, 2]},
                       'controller': {'kind': 'pid', 'Kp': 0.5, 'Ti': 2.0}})
    d = design(spec)
    with pytest.raises(SynthesisError, match='ripple-free') as err:
        d.require('mbdr')
    assert err.value.key == 'mbdr.variant' and d.G2 is None and d.controllers.G2 is None
    assert d.require('fast') is d and d.require('ic') is d      # the loops that do not use G2 are designed


def test_filtered_pid_is_forward_euler_integral_plus_backward_difference_filtered_derivative():
    # independent reference: each term discretised by python-control, then summed
    Kp, Ti, Td, Nd, T = 6.0, 0.12, 0.05, 10.0, 0.1
    s = ct.tf('s')
    ref = (Kp + ct.sample_system(Kp / (Ti * s), T, method='euler')
           + ct.sample_system(Kp * Td * s / (Td / Nd * s + 1), T, method='backward_diff'))
    np.testing.assert_allclose(evaluate(pid_discrete(Kp, Ti, Td, T, Nd), Z), evaluate(ref, Z), rtol=1e-12)
    # without the filter it is the paper's [49]
    q = [Kp * (1 + Td / T), -Kp * (1 + 2 * Td / T - T / Ti), Kp * Td / T]
    np.testing.assert_allclose(evaluate(pid_discrete(Kp, Ti, Td, T), Z),
                               evaluate(ct.tf(q, [1, -1, 0], T), Z), rtol=1e-12)


def test_a_pid_with_derivative_gives_a_proper_mbdr_pair_for_the_ugv():
    spec = parse_loop({'T': 0.1, 'N': 3, 'plant': {'num': [0.1276], 'den': [0.1235, 1]},
                       'controller': {'kind': 'pid', 'Kp': 6, 'Ti': 0.12, 'Td': 0.05}})
    d = design(spec).require('mbdr')
    for tf in (d.GR, d.G1, d.G2, d.MT):
        assert len(np.trim_zeros(tf.num[0][0], 'f')) <= len(tf.den[0][0])
    # M is the continuous loop with the filtered PID, sampled
    s = ct.tf('s')
    C = 6 * (1 + 1 / (0.12 * s) + 0.05 * s / (0.005 * s + 1))
    M = ct.feedback(C * 0.1276 / (0.1235 * s + 1), 1)
    np.testing.assert_allclose(evaluate(d.MT, Z), evaluate(ct.sample_system(M, 0.1, 'zoh'), Z), rtol=1e-7)


def test_the_ideal_derivative_on_a_first_order_model_refuses_mbdr_and_names_the_filter():
    spec = parse_loop({'T': 0.1, 'N': 3, 'plant': {'num': [0.1276], 'den': [0.1235, 1]},
                       'controller': {'kind': 'pid', 'Kp': 6, 'Ti': 0.12, 'Td': 0.05, 'Nd': math.inf}})
    d = design(spec)
    with pytest.raises(SynthesisError, match='improper') as err:
        d.require('mbdr')
    assert err.value.key == 'controller.Nd' and d.require('fast') is d


def test_a_design_is_made_once_per_spec_value_and_is_the_one_a_fresh_synthesis_gives():
    """The study designs each loop several times (a scenario's check, its two wheels, the run, the
    analysis): equal specs share one design, which is what synthesising afresh gives; any other spec (a
    model gain, N, the variant, another file's name in its errors) gets its own."""
    loop = {**UGV, 'model': {'num': [0.2], 'den': [0.2, 1]}}
    first, again = design(parse_loop(loop, 'a')), design(parse_loop(dict(loop), 'a'))
    assert again is first
    fresh = _checked_design(parse_loop(loop, 'a'))
    for name in ('GR', 'G1', 'G2', 'model_T', 'plant_T', 'MT', 'MNT'):
        a, b = getattr(first, name), getattr(fresh, name)
        np.testing.assert_array_equal(a.num[0][0], b.num[0][0])
        np.testing.assert_array_equal(a.den[0][0], b.den[0][0])
    others = [{**loop, 'model': {'num': [0.2 + 1e-12], 'den': [0.2, 1]}}, {**loop, 'N': loop['N'] + 1},
              {**loop, 'mbdr': {'variant': 'ripple-free'}}]
    assert all(design(parse_loop(o, 'a')) is not first for o in others)
    assert design(parse_loop(loop, 'b')) is not first
