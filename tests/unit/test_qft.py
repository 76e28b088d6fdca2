"""QFT: margins of |1+L| ≥ μ, Nichols bounds against a grid oracle, the DR equivalent open loop, gain scan."""
import control as ct
import numpy as np
import pytest

from dr_ugv_control.loopfile import parse_loop
from dr_ugv_control.qft import (
    Spec,
    analyze_strategy,
    bound_phases,
    forbidden_band,
    gain_scan,
    margins_from_mu,
    open_loop,
)
from dr_ugv_control.simulate import simulate
from dr_ugv_control.synthesis import design

UGV_MISMATCH = {'T': 0.1, 'N': 3, 'plant': {'num': [0.1276], 'den': [0.1235, 1]},
                'model': {'num': [0.2], 'den': [0.2, 1]}, 'controller': {'kind': 'pid', 'Kp': 6, 'Ti': 0.12}}


def test_margins_lie_on_the_mu_circle():
    mg = margins_from_mu(0.3)
    assert mg.gm == pytest.approx(1 / 0.7)
    assert mg.pm_deg == pytest.approx(17.2539, abs=1e-3)
    # L = -1/GM on the negative real axis and the unit-gain L at phase -180° + PM both have |1 + L| = μ
    assert abs(1 - 1 / mg.gm) == pytest.approx(0.3)
    assert abs(1 + np.exp(1j * np.radians(-180 + mg.pm_deg))) == pytest.approx(0.3)
    assert mg.pm_paper_deg == pytest.approx(360 - mg.pm_deg)   # the paper's printed formula
    with pytest.raises(ValueError):
        margins_from_mu(1.2)


@pytest.mark.parametrize('m', [0.3, 0.6, 0.95, 1.5, 15.0])
def test_forbidden_band_matches_grid_oracle(m):
    phase = np.arange(-360, 0.1, 2.5)
    db = np.linspace(-40, 40, 641)
    lo, hi = forbidden_band(m, phase)
    P, G = np.meshgrid(np.radians(phase), 10 ** (db / 20), indexing='ij')
    inside = np.abs(1 + G * np.exp(1j * P)) < m                     # the oracle
    band = ((db[None, :] > np.nan_to_num(lo, nan=np.inf)[:, None])
            & (db[None, :] < np.nan_to_num(hi, nan=-np.inf)[:, None]))
    # grid points within 0.2 dB of a bound edge can go either way
    edge = (np.abs(db[None, :] - np.nan_to_num(hi, nan=1e9)[:, None]) < 0.2) | \
           (np.abs(db[None, :] - np.nan_to_num(lo, nan=1e9)[:, None]) < 0.2)
    assert np.array_equal(inside & ~edge, band & ~edge)


def test_bound_phases_include_the_contour_ends():
    ph = bound_phases(0.3)
    lo, hi = forbidden_band(0.3, ph)
    ok = np.isfinite(hi)
    assert np.allclose(lo[ok][[0, -1]], hi[ok][[0, -1]])            # closed at both ends
    edge = np.degrees(np.arcsin(0.3))          # tangents from L = 0 to the circle |1 + L| = 0.3
    assert ph[ok][0] == pytest.approx(-180 - edge) and ph[ok][-1] == pytest.approx(-180 + edge)


def test_fast_equivalent_open_loop_is_GR_times_plant():
    d = design(parse_loop(UGV_MISMATCH))
    omega = np.array([0.1, 1.0, 10.0, 30.0])
    L = open_loop(d, 'fast', 'real', omega)
    expected = [complex((d.GR * d.plant_T)(np.exp(1j * w * d.T))) for w in omega]
    np.testing.assert_allclose(L, expected, rtol=1e-9)


def test_ic_does_not_reject_a_constant_disturbance():
    """Constant d under IC: Y/D(0) is the mean steady-state y over a metaperiod (simulator), close to
    (N-1) M(1) / (P(1) + (N-1) M(1)), the value for a command constant over the metaperiod."""
    d = design(parse_loop(UGV_MISMATCH))
    S0 = 1 / (1 + open_loop(d, 'ic', 'real', [1e-9])[0])
    y = simulate(d, 'ic', 600, r=0.0, d=1.0).y
    assert S0 == pytest.approx(np.mean(y[-3:]), abs=1e-6)
    P1, M1 = 0.1276, 0.2
    assert abs(S0) == pytest.approx(2 * M1 / (P1 + 2 * M1), rel=0.01)


def test_spec_verdicts_follow_the_bounds():
    d = design(parse_loop(UGV_MISMATCH))
    spec = Spec(0.6, 1.5)
    omega = np.array([0.2, 1.0, 5.0, 30.0])
    r = analyze_strategy(d, 'mbdr', spec, omega)
    np.testing.assert_array_equal(r.margin_ok, np.abs(1 + r.L_real) >= 0.6)
    np.testing.assert_array_equal(r.disturbance_ok, np.abs(1 + r.L_real) >= 1.5 / omega)


def test_gain_scan_stability_edge_is_the_root_locus_crossing():
    """Fast UGV loop: the scan's stable gains are those where every root of 1 + k G_R P is in |z| < 1."""
    d = design(parse_loop(UGV_MISMATCH))
    gains = np.linspace(1, 10, 181)
    scan = gain_scan(d, 'fast', Spec(0.6, 1.5), np.array([1.0]), gains, dense=50)
    rho = [np.abs(ct.feedback(k * d.GR * d.plant_T, 1).poles()).max() for k in gains]
    np.testing.assert_array_equal(scan.rho < 1, np.array(rho) < 1)
    assert 0 < (scan.rho < 1).sum() < gains.size


def test_gain_scan_ranges():
    d = design(parse_loop(UGV_MISMATCH))
    spec = Spec(0.6, 1.5)
    scan = gain_scan(d, 'mbdr', spec, np.array([0.2, 1.0, 5.0]), np.logspace(-1, 1, 21))
    for a, b in scan.ranges():
        inside = (scan.gains >= a) & (scan.gains <= b)
        assert scan.feasible[inside].all()
    assert not gain_scan(d, 'ic', spec, np.array([0.2]), np.logspace(-1, 1, 11)).ranges()
