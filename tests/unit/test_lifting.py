"""Lifting: periods (eq. 3), Kranc operators (eqs. 6-8), block algebra and IC switch (eqs. 9-11),
the periodic closed loops, and the lifted model against the time-domain simulator."""
import dataclasses

import control as ct
import numpy as np
import pytest
from scipy import signal

from dr_ugv_control import lifting as lf
from dr_ugv_control.loopfile import parse_loop
from dr_ugv_control.loops import (
    ANALYSIS_STRATEGIES,
    closed_loop,
    lifted_loop_algebra,
    loop_parts,
    periodic_loop,
)
from dr_ugv_control.simulate import simulate
from dr_ugv_control.synthesis import design

from conftest import EX1_MODEL, EX1_REAL, EX2_MODEL, ex2_real

PID1 = {'kind': 'pid', 'Kp': 8, 'Ti': 3.2, 'Td': 0.2}
PI2 = {'num': [3.5, -3], 'den': [1, -1], 'dt': 1}


def ex1_real(N):
    return parse_loop({'T': 0.1, 'N': N, 'plant': EX1_REAL, 'model': EX1_MODEL, 'controller': PID1})


def ex2_real_loop(N, gain=0.13, pole=0.92):
    return parse_loop({'T': 1, 'N': N, 'plant': ex2_real(gain, pole), 'model': EX2_MODEL, 'controller': PI2})


# ---- periods (eq. 3)

def test_metaperiod_lcm_gcd():
    mp = lf.metaperiod(0.2, 0.3)
    assert mp.T0 == pytest.approx(0.6) and mp.T == pytest.approx(0.1)
    assert mp.counts == (3, 2) and mp.steps == 6
    assert lf.metaperiod(0.1, 0.3).counts == (3, 1)


@pytest.mark.parametrize('periods', [(1.0, 2 ** 0.5), (0.1, np.pi / 10), (0.1, -0.3), (0.1, float('nan'))])
def test_metaperiod_refuses_irrational_or_bad(periods):
    with pytest.raises(lf.PeriodError):
        lf.metaperiod(*periods)


def test_inconsistent_operator_periods_refused():
    G = ct.tf([1], [1, -0.5], 0.25)
    with pytest.raises(lf.PeriodError, match='does not divide'):
        lf.kranc_zoh(G, 0.1, 0.1)
    with pytest.raises(lf.PeriodError, match='common multiple'):
        lf.kranc_zoh(ct.tf([1], [1, 1]), 0.1, 0.2, T0=0.3)
    with pytest.raises(lf.PeriodError):
        lf.kranc_dig(ct.tf([1], [1, 1]), 0.1, 0.1)


# ---- Kranc operators against independent references

def test_kranc_zoh_coprime_rates_match_exact_continuous_simulation():
    """Nu = 2 (Tu = 0.3), Ny = 3 (Ty = 0.2), T0 = 0.6: against scipy's exact ZOH simulation."""
    G = ct.tf([1.5, 0.3], [1, 2, 0.75])
    Gl = lf.kranc_zoh(G, 0.3, 0.2)
    assert (Gl.ninputs, Gl.noutputs) == (2, 3) and Gl.dt == pytest.approx(0.6)
    rng = np.random.default_rng(0)
    K = 12
    ul = rng.normal(size=(2, K))
    y_lift = np.asarray(ct.forced_response(Gl, U=ul).outputs).T.reshape(-1)   # y(0.2 k)
    t = np.arange(6 * K) * 0.1
    u = np.repeat(ul.T.reshape(-1), 3)                                         # held for 0.3 s
    num, den = G.num[0][0], G.den[0][0]
    _, y, _ = signal.lsim((num, den), u, t, interp=False)
    np.testing.assert_allclose(y_lift, y[::2], atol=1e-10)


def test_kranc_zoh_single_rate_is_zoh_c2d():
    G = ct.tf([1.5], [1, 2, 0.75])
    Gl = lf.kranc_zoh(G, 0.3, 0.3)
    Gd = ct.sample_system(G, 0.3, 'zoh')
    for z in (1.2, 0.5 + 0.7j, -1.5):
        assert complex(Gl(z)) == pytest.approx(complex(Gd(z)), abs=1e-12)


def test_kranc_dig_zero_stuffed_input_eq8():
    """Input every 2T, zero in between, output every T: against forced_response on the stuffed input."""
    G = ct.tf([0.3, 0.1], [1, -1.2, 0.5], 0.5)
    Gl = lf.kranc_dig(G, 1.0, 0.5)
    assert (Gl.ninputs, Gl.noutputs) == (1, 2)
    rng = np.random.default_rng(1)
    us = rng.normal(size=20)
    stuffed = np.zeros(40)
    stuffed[::2] = us
    y = np.asarray(ct.forced_response(G, U=stuffed).outputs)
    y_lift = np.asarray(ct.forced_response(Gl, U=us[None, :]).outputs).T.reshape(-1)
    np.testing.assert_allclose(y_lift, y, atol=1e-12)


def test_ic_switch_takes_sample_0_from_real_and_the_rest_from_model():
    T, N = 0.1, 3
    real = ct.sample_system(ct.tf([2], [1, 3]), T, 'zoh')
    model = ct.sample_system(ct.tf([1], [1, 1]), T, 'zoh')
    sw = lf.ic_switch(lf.kranc_zoh(real, T, T, N * T), lf.kranc_zoh(model, T, T, N * T))
    u = np.random.default_rng(2).normal(size=30)
    yr = np.asarray(ct.forced_response(real, U=u).outputs)
    ym = np.asarray(ct.forced_response(model, U=u).outputs)
    expected = np.where(np.arange(30) % N == 0, yr, ym)
    got = np.asarray(ct.forced_response(sw, U=u.reshape(-1, N).T).outputs).T.reshape(-1)
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_block_algebra_checks_sizes_and_metaperiods():
    A = lf.kranc_zoh(ct.tf([1], [1, 1]), 0.1, 0.1, 0.3)
    B = lf.kranc_zoh(ct.tf([1], [1, 1]), 0.1, 0.1, 0.4)
    with pytest.raises(lf.PeriodError):
        lf.series(A, B)
    with pytest.raises(ValueError):
        lf.feedback(A, lf.slow_sampler(3, 0.1))
    # feedback is forward (I + back forward)^-1 (eqs. 9-10)
    K = lf.kranc_dig(ct.tf([2, -1], [1, -1], 0.1), 0.1, 0.1, 0.3)
    z = 1.3 + 0.4j
    F, Kz = A(z), K(z)
    assert np.allclose(lf.feedback(K, A)(z), Kz @ np.linalg.inv(np.eye(3) + F @ Kz))


# ---- closed loops

@pytest.mark.parametrize('N', [1, 2, 3, 4])
@pytest.mark.parametrize('which', ['ex1', 'ex2'])
@pytest.mark.parametrize('strategy', ANALYSIS_STRATEGIES)
def test_periodic_loop_equals_kranc_block_algebra(which, N, strategy):
    """Two constructions: periodic loop at T lifted, and eqs. 9-11 with the continuous plant (Ex. 1)."""
    spec = ex1_real(N) if which == 'ex1' else ex2_real_loop(N)
    parts = loop_parts(design(spec), 'real')
    algebra = lifted_loop_algebra(dataclasses.replace(parts, plant=spec.plant, model=spec.model), strategy)
    for inp in ('reference', 'disturbance'):
        lifted = closed_loop(parts, strategy, inp)
        for z in (1.7, 0.3 + 1.1j, -1.4 + 0.2j):
            np.testing.assert_allclose(lifted(z), algebra[inp](z), rtol=1e-8, atol=1e-10)


def test_fast_loop_spectral_radius_is_closed_loop_pole_to_the_N():
    d = design(ex1_real(3))
    poles = ct.feedback(d.GR * d.plant_T, 1).poles()
    assert lf.spectral_radius(periodic_loop(loop_parts(d), 'fast')) == pytest.approx(np.abs(poles).max() ** 3)


def test_ic_with_perfect_model_adds_the_model_poles():
    """With plant = model, IC's spectrum is the fast loop's plus the (uncontrollable) model-error modes."""
    d = design(parse_loop({'T': 1, 'N': 4, 'plant': EX2_MODEL, 'controller': PI2}))
    rho_fast = np.abs(ct.feedback(d.GR * d.model_T, 1).poles()).max() ** 4
    rho_ic = lf.spectral_radius(periodic_loop(loop_parts(d, 'model'), 'ic'))
    assert rho_ic == pytest.approx(max(rho_fast, 0.9 ** 4))


def test_ex2_real_spectral_radius_against_characteristic_polynomial():
    """Fast loop with 0.13/(z^3(z-0.92)): roots of (z-1) z^3 (z-0.92) + 0.13 (3.5z - 3)."""
    d = design(ex2_real_loop(4))
    char = np.polyadd(np.polymul([1, -1], [1, -0.92, 0, 0, 0]), 0.13 * np.array([3.5, -3]))
    assert lf.spectral_radius(periodic_loop(loop_parts(d), 'fast')) == pytest.approx(
        np.abs(np.roots(char)).max() ** 4)


# ---- against the time-domain simulator

def _lifted_output(parts, strategy, r, d):
    N = parts.N
    lifted = periodic_loop(parts, strategy).select([0, 1], [0]).lift()
    w = np.stack([r, d], 1).reshape(-1, 2 * N).T
    return np.asarray(ct.forced_response(lifted, U=w).outputs).T.reshape(-1)


@pytest.mark.parametrize('N', [1, 2, 3, 4, 5])
@pytest.mark.parametrize('which', ['continuous', 'discrete'])
@pytest.mark.parametrize('strategy', ANALYSIS_STRATEGIES)
def test_lifted_output_equals_simulator(which, N, strategy):
    spec = ex1_real(N) if which == 'continuous' else ex2_real_loop(N)
    des = design(spec)
    rng = np.random.default_rng(10 * N + len(strategy))
    K = 40 * N
    r, d = rng.normal(size=K), rng.normal(size=K)
    sim = simulate(des, strategy, K, r=r, d=d)
    y = _lifted_output(loop_parts(des), strategy, r, d)
    scale = max(1.0, np.abs(sim.y).max())
    np.testing.assert_allclose(y / scale, sim.y / scale, atol=1e-9)


@pytest.mark.parametrize('Td', [0.0, 0.05])      # the paper's PI, and a PID with its derivative filter
def test_ugv_lifted_output_equals_simulator(Td):
    spec = parse_loop({'T': 0.1, 'N': 3, 'plant': {'num': [0.1276], 'den': [0.1235, 1]},
                       'model': {'num': [0.2], 'den': [0.2, 1]},
                       'controller': {'kind': 'pid', 'Kp': 6, 'Ti': 0.12, 'Td': Td}})
    des = design(spec)
    rng = np.random.default_rng(5)
    r, d = rng.normal(size=90), rng.normal(size=90)
    for strategy in ANALYSIS_STRATEGIES:
        sim = simulate(des, strategy, 90, r=r, d=d)
        np.testing.assert_allclose(_lifted_output(loop_parts(des), strategy, r, d), sim.y, atol=1e-9)
