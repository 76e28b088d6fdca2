"""Each strategy against hand-written difference equations and python-control interconnections."""
import control as ct
import numpy as np
import pytest

from dr_ugv_control.loopfile import parse_loop
from dr_ugv_control.patterns import MeasurementPattern
from dr_ugv_control.simulate import simulate
from dr_ugv_control.strategies import MBDR, make_strategy
from dr_ugv_control.synthesis import design

from conftest import EX1_MODEL, EX1_REAL, UGV, ex2_real

T, K_SERVO, TAU = 0.1, 0.1276, 0.1235
UGV_MISMATCH = {**UGV, 'model': {'num': [0.2], 'den': [0.2, 1]}}


def first_order(K, tau):
    a = np.exp(-T / tau)
    return a, K * (1 - a)


def lti_step(sys, K):
    return ct.forced_response(sys, np.arange(K) * sys.dt, np.ones(K)).outputs


def test_fast_loop_is_the_pi_difference_equation():
    a, b = first_order(K_SERVO, TAU)
    K, y, u_prev, e_prev, ys = 60, 0.0, 0.0, 0.0, []
    for _ in range(K):
        e = 1 - y
        u = u_prev + 6 * e - e_prev          # eq. 13
        ys.append(y)
        y, u_prev, e_prev = a * y + b * u, u, e
    np.testing.assert_allclose(simulate(parse_loop(UGV), 'fast', K).y, ys, atol=1e-12)


def test_fast_loop_equals_python_control_feedback(ex1):
    d = design(parse_loop(ex1))
    np.testing.assert_allclose(simulate(d, 'fast', 200).y, lti_step(ct.feedback(d.GR * d.plant_T, 1), 200),
                               atol=1e-10)


def ic_by_hand(N, K, reset_model=False):
    a, b = first_order(K_SERVO, TAU)
    am, bm = first_order(0.2, 0.2)
    y = ym = u_prev = e_prev = 0.0
    ys = []
    for k in range(K):
        if k % N == 0 and reset_model:
            ym = y
        y_used = y if k % N == 0 else ym
        e = 1 - y_used
        u = u_prev + 6 * e - e_prev
        ys.append(y)
        y, ym, u_prev, e_prev = a * y + b * u, am * ym + bm * u, u, e
    return np.array(ys)


def test_ic_uses_real_samples_on_the_slow_grid_and_a_never_reset_model_between():
    sim = simulate(parse_loop(UGV_MISMATCH), 'ic', 90).y
    np.testing.assert_allclose(sim, ic_by_hand(3, 90), atol=1e-12)
    assert np.abs(sim - ic_by_hand(3, 90, reset_model=True)).max() > 1e-2   # the test can tell a reset


def mbdr_by_hand(d, N, K, G1_every_period=False, hold=True):
    b1, a1 = (np.squeeze(x) for x in (d.G1.num[0][0], d.G1.den[0][0]))
    b2, a2 = (np.squeeze(x) for x in (d.G2.num[0][0], d.G2.den[0][0]))
    a, b = first_order(K_SERVO, TAU)
    y, e_hist, v_hist, w_hist, u_hist, ys = 0.0, [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3, []
    v = 0.0
    for k in range(K):
        if k % N == 0 or G1_every_period:
            e_hist = [1 - y] + e_hist[:2]
            v = b1 @ e_hist - a1[1:] @ v_hist[:2]
            v_hist = [v] + v_hist[:2]
        w = v if (hold or k % N == 0) else 0.0
        w_hist = [w] + w_hist[:2]
        u = b2 @ w_hist - a2[1:] @ u_hist[:2]
        u_hist = [u] + u_hist[:2]
        ys.append(y)
        y = a * y + b * u
    return np.array(ys)


def test_mbdr_is_slow_g1_held_then_fast_g2():
    d = design(parse_loop(UGV_MISMATCH))
    sim = simulate(d, 'mbdr', 90).y
    np.testing.assert_allclose(sim, mbdr_by_hand(d, 3, 90), atol=1e-10)
    assert np.abs(sim - mbdr_by_hand(d, 3, 90, G1_every_period=True)).max() > 1e-2
    assert np.abs(sim - mbdr_by_hand(d, 3, 90, hold=False)).max() > 1e-2


@pytest.mark.parametrize('loop', ['ugv', 'ex1', 'ex2'])
def test_mbdr_with_a_perfect_model_matches_m_at_the_slow_samples(loop, ex1, ex2):
    d = design(parse_loop({'ugv': UGV, 'ex1': ex1, 'ex2': ex2}[loop]))
    K = 40 * d.N
    y = simulate(d, 'mbdr', K).y
    np.testing.assert_allclose(y[::d.N], lti_step(d.MNT, K // d.N), atol=1e-9)


def test_mbdr_with_n_1_is_the_lti_loop_g1_g2_plant():
    d = design(parse_loop({**UGV, 'N': 1}))
    np.testing.assert_allclose(simulate(d, 'mbdr', 80).y,
                               lti_step(ct.feedback(d.G1 * d.G2 * d.plant_T, 1), 80), atol=1e-10)


def test_example1_without_mismatch_ic_equals_fast(ex1):
    spec = parse_loop(ex1)
    np.testing.assert_allclose(simulate(spec, 'ic', 600).y, simulate(spec, 'fast', 600).y, atol=1e-12)


def test_example1_with_mismatch_ic_is_slow_and_mbdr_settles_like_fast(ex1):
    spec = parse_loop({**ex1, 'plant': EX1_REAL, 'model': EX1_MODEL})
    y = {s: simulate(spec, s, 601).y for s in ('fast', 'ic', 'mbdr')}
    assert abs(1 - y['ic'][600]) > 0.3                # still far from the reference at 60 s
    for s in ('fast', 'mbdr'):
        assert abs(1 - y[s][600]) < 1e-3
        assert np.abs(1 - y[s][300:]).max() < 0.05    # settled by 30 s


def test_example2_real_plant_single_rate_unstable_ic_and_mbdr_stable(ex2):
    spec = parse_loop({**ex2, 'plant': ex2_real(0.13, 0.92), 'model': ex2['plant']})
    y = {s: simulate(spec, s, 2000).y for s in ('fast', 'ic', 'mbdr')}
    assert np.abs(y['fast'][-100:]).max() > 1e3
    for s in ('ic', 'mbdr'):                           # a bounded N-periodic steady state
        tail = y[s][-100:]
        assert np.abs(tail[4:] - tail[:-4]).max() < 1e-6 and np.abs(1 - tail).max() < 0.1
    assert np.abs(1 - y['mbdr'][-100::4]).max() < 1e-6  # MBDR has no error at the slow samples


def test_missing_samples_do_what_the_docs_say():
    d = design(parse_loop(UGV_MISMATCH))
    fast, ic, mbdr = (make_strategy(s, d.controllers) for s in ('fast', 'ic', 'mbdr'))
    for s in (fast, ic, mbdr):
        s.update(1.0, 0.4)
        s.update(1.0, None)
    assert fast.signals['output_used'] == 0.4
    assert ic.signals['output_used'] == ic.signals['model_output'] != 0.4
    assert isinstance(mbdr, MBDR)
    mbdr.update(1.0, None)
    x_slow, v = mbdr.slow.x.copy(), mbdr.v
    mbdr.update(1.0, None)                      # k = 3: the slow sample is lost
    np.testing.assert_array_equal(mbdr.slow.x, x_slow)
    assert mbdr.v == v and mbdr.missing == 1     # only the slow-grid sample was needed
    mbdr.update(1.0, 0.9)                       # off the slow grid: not used
    assert mbdr.ignored == 1 and mbdr.v == v


def test_random_losses_run_and_use_only_the_pattern_samples():
    spec = parse_loop(UGV_MISMATCH)
    pattern = MeasurementPattern(N=3, kind='random', p_loss=0.4, seed=3)
    res = simulate(spec, 'ic-realign', 300, pattern=pattern)
    np.testing.assert_array_equal(res.measured, MeasurementPattern(N=3, kind='random', p_loss=0.4,
                                                                   seed=3).mask(300))
    assert abs(1 - res.y[-1]) < 0.05 and np.isfinite(res.u).all()
