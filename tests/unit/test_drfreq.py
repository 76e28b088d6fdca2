"""Dual-rate frequency response (eq. 5, [47]) against analytic results and brute-force simulation."""
import control as ct
import numpy as np
import pytest

from dr_ugv_control import lifting as lf
from dr_ugv_control.drfreq import dr_freqresp, dr_freqresp_bruteforce, exact_grid, loop_freqresp
from dr_ugv_control.loopfile import parse_loop
from dr_ugv_control.loops import ANALYSIS_STRATEGIES, loop_parts, periodic_loop
from dr_ugv_control.simulate import simulate
from dr_ugv_control.synthesis import design

from conftest import EX1_MODEL, EX1_REAL, EX2_MODEL, ex2_real

UGV_MISMATCH = {'T': 0.1, 'N': 3, 'plant': {'num': [0.1276], 'den': [0.1235, 1]},
                'model': {'num': [0.2], 'den': [0.2, 1]}, 'controller': {'kind': 'pid', 'Kp': 6, 'Ti': 0.12}}


def _design(loop, N):
    return design(parse_loop({**loop, 'N': N}))


def test_fast_loop_is_the_single_rate_closed_loop_without_aliases():
    d = _design(UGV_MISMATCH, 3)
    omega = np.linspace(0.05, np.pi / d.T, 40)
    fr = loop_freqresp(loop_parts(d), 'fast', 'reference', omega)
    Tcl = ct.feedback(d.GR * d.plant_T, 1)
    expected = np.array([complex(Tcl(np.exp(1j * w * d.T))) for w in omega])
    np.testing.assert_allclose(fr.fundamental, expected, atol=1e-12)
    assert np.abs(fr.gains[1:]).max() < 1e-12


def test_ic_with_perfect_model_tracks_like_the_fast_loop():
    """Paper sec. 6: without mismatch fast and IC have the same Y/R (and IC has no aliases in Y/R)."""
    d = design(parse_loop({'T': 0.1, 'N': 3, 'plant': EX1_MODEL,
                           'controller': {'kind': 'pid', 'Kp': 8, 'Ti': 3.2, 'Td': 0.2}}))
    omega = np.logspace(-2, np.log10(np.pi / d.T), 30)
    ic = loop_freqresp(loop_parts(d), 'ic', 'reference', omega)
    fast = loop_freqresp(loop_parts(d), 'fast', 'reference', omega)
    np.testing.assert_allclose(ic.gains, fast.gains, atol=1e-10)


def test_eq5_for_a_single_rate_lifted_system_is_evalfr():
    G = ct.sample_system(ct.tf([1], [1, 1]), 0.2, 'zoh')
    Gl = lf.kranc_zoh(G, 0.2, 0.2, 0.6)
    omega = np.array([0.3, 2.0, 9.0])
    fr = dr_freqresp(Gl, omega)
    np.testing.assert_allclose(fr.fundamental, [complex(G(np.exp(1j * w * 0.2))) for w in omega], atol=1e-12)
    np.testing.assert_allclose(fr.alias_omega[1], omega + 2 * np.pi / 0.6)


@pytest.mark.parametrize('N', [1, 2, 3, 4, 5])
@pytest.mark.parametrize('which', ['ex1', 'ex2', 'ugv'])
@pytest.mark.parametrize('inp', ['reference', 'disturbance'])
def test_lifted_response_equals_brute_force_on_exact_grid(which, N, inp):
    loop = {'ex1': {'T': 0.1, 'plant': EX1_REAL, 'model': EX1_MODEL,
                    'controller': {'kind': 'pid', 'Kp': 8, 'Ti': 3.2, 'Td': 0.2}},
            'ex2': {'T': 1, 'plant': ex2_real(0.13, 0.92), 'model': EX2_MODEL,
                    'controller': {'num': [3.5, -3], 'den': [1, -1], 'dt': 1}},
            'ugv': UGV_MISMATCH}[which]
    d = _design(loop, N)
    col = 0 if inp == 'reference' else 1
    omega = exact_grid(d.T, N, window=4, count=4 * N)[::3]
    for strategy in ANALYSIS_STRATEGIES:
        ps = periodic_loop(loop_parts(d), strategy).select([col], [0])
        if lf.spectral_radius(ps) >= 1:
            continue                      # no steady state to simulate (Example 2's fast loop)
        lifted = dr_freqresp(ps.lift(), omega)
        brute = dr_freqresp_bruteforce(ps, omega, window=4, tol=1e-11)
        np.testing.assert_allclose(lifted.gains, brute.gains, atol=1e-6)


@pytest.mark.parametrize('strategy', ['ic', 'mbdr'])
def test_components_against_the_core_simulator(strategy):
    """Real sinusoids through the lead's simulator, projected on every component: cos + j sin."""
    d = _design(UGV_MISMATCH, 3)
    N, T = d.N, d.T
    W = 8 * N                                  # window: 8 metaperiods
    w = 2 * np.pi * 5 / (W * T)                # on the exact grid
    settle = 600
    k = np.arange(settle + W)
    yc = simulate(d, strategy, k.size, r=np.cos(w * k * T)).y
    ys = simulate(d, strategy, k.size, r=np.sin(w * k * T)).y
    y = (yc + 1j * ys)[settle:]
    kw = k[settle:]
    proj = [np.mean(y * np.exp(-1j * (w + m * 2 * np.pi / (N * T)) * kw * T)) for m in range(N)]
    fr = loop_freqresp(loop_parts(d), strategy, 'reference', [w])
    np.testing.assert_allclose(fr.gains[:, 0], proj, atol=1e-6)


def test_bruteforce_refuses_an_unstable_loop():
    d = _design({'T': 1, 'plant': ex2_real(0.13, 0.92), 'model': EX2_MODEL,
                 'controller': {'num': [3.5, -3], 'den': [1, -1], 'dt': 1}}, 4)
    with pytest.raises(ValueError, match='unstable'):
        dr_freqresp_bruteforce(periodic_loop(loop_parts(d), 'fast').select([0], [0]), [0.1])
