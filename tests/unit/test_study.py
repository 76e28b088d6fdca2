"""The robustness study (dr_ugv_experiments.study): its points, a small study end to end on a local Dask
cluster against the points computed one by one, resume after an interruption, maps equal to the table."""
import csv
import json
import math

import numpy as np
import pytest

from dr_ugv_control.synthesis import design
from dr_ugv_experiments.study.engine import run_study
from dr_ugv_experiments.study.evaluate import evaluate
from dr_ugv_experiments.study.outputs import (
    BOTH,
    IC_FAILED,
    MBDR_FAILED,
    NEITHER,
    PAPER_POWER_CUT,
    example_coordinates,
    factorial_effects,
    plot_energy,
    plot_stability,
    plot_unmodelled,
    plot_xte_ratio,
    verdict,
    win_rate,
    write_report,
    write_table,
)
from dr_ugv_experiments.study.spec import LIFTED_SATURATION_V, StudyError, parse_study

from conftest import small_h


@pytest.fixture(scope='module')
def small(tmp_path_factory):
    """A folder with small.yaml: the default scenario on a small H, 30 simulated seconds at most."""
    folder = tmp_path_factory.mktemp('small')
    small_h(folder, duration_limit=30.0, name='small')
    return folder


def study(folder, **changes):
    data = {'name': 'tiny', 'scenario': 'small.yaml', 'sampling': 'random', 'samples': 6, 'seed': 3,
            'strategies': ['ic', 'mbdr'], 'reference': 'fast',
            'axes': {'gain_ratio': [0.5, 2.0], 'tau_ratio': [0.5, 2.0], 'N': [1, 3, 5], 'loss': [0.0, 0.4],
                     'disturbance': [0.0, 1.0], 'saturation': [True, False]}, **changes}
    return parse_study(data, str(folder / 'tiny.yaml'), base=folder)


def test_the_points_are_the_draws_times_the_strategies_and_each_scenario_has_its_values(small):
    s = study(small)
    draws = [p for p in s.points if not p.question]
    assert len(draws) == 6 * 3 and len(s.points) == len(draws) + 12          # + the two questions' points
    assert study(small).points == s.points                                    # the same seed: the same draws
    for p in draws:
        v = p.values
        assert 0.5 <= v['gain_ratio'] <= 2 and 0.5 <= v['tau_ratio'] <= 2 and 0 <= v['loss'] <= 0.4
        assert v['N'] == 1 if p.strategy == 'fast' else v['N'] in (1, 3, 5)
        scn = s.scenario(p)
        model = scn.loops['left'].model
        assert model.num[0][0][-1] == pytest.approx(v['gain_ratio'] * 0.1276)
        assert model.den[0][0][0] == pytest.approx(v['tau_ratio'] * 0.1235)
        assert (scn.strategy, scn.N, scn.disturbance.amplitude) == (p.strategy, v['N'], v['disturbance'])
        assert scn.sensor.p_loss == (v['loss'] if v['loss'] > 0 else 0.0)
        assert scn.servos['right'].saturation == (11.1 if v['saturation'] else LIFTED_SATURATION_V)
    grid = study(small, sampling='grid', axes={'N': [1, 3], 'loss': [0.0, 0.2, 0.4]})
    pairs = sorted((p.values['N'], p.values['loss']) for p in grid.points
                   if not p.question and p.strategy == 'ic')
    assert pairs == [(n, x) for n in (1, 3) for x in (0.0, 0.2, 0.4)]


@pytest.mark.parametrize('change, key', [({'axes': {'gain': [1.0]}}, 'axes.gain'),
                                         ({'axes': {'N': [0, 3]}}, 'axes.N'),
                                         ({'axes': {'loss': [0.2, 1.5]}}, 'axes.loss'),
                                         ({'strategies': ['pid']}, 'strategies'),
                                         ({'scenario': 'absent.yaml'}, 'scenario'),
                                         ({'samples': 0}, 'samples')])
def test_a_bad_study_file_names_its_key(small, change, key):
    with pytest.raises(StudyError) as err:
        study(small, **change)
    assert err.value.key == key and str(err.value).startswith(str(small / 'tiny.yaml'))


def test_a_small_study_on_a_local_cluster_resumes_and_its_maps_are_its_table(small, tmp_path):
    s = study(small)
    computed = []
    rows = run_study(s, tmp_path, jobs=2, on_row=computed.append)
    assert len(rows) == len(s.points) and len(computed) == len(rows)
    # every row is what the point gives computed here, one by one, without Dask
    for i in (0, 7, len(rows) - 1):
        direct = evaluate(s.scenario(s.points[i]))
        assert {k: rows[i][k] for k in direct} == pytest.approx(direct, nan_ok=True)
    # an interrupted study: three points' results lost; the rerun, on a cluster given by its scheduler's
    # address, computes those three only
    lost = [rows[i]['key'] for i in (1, 4, 9)]
    for key in lost:
        (tmp_path / 'cache' / f'{key}.json').unlink()
    again = []
    from distributed import LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        rerun = run_study(s, tmp_path, scheduler=cluster.scheduler_address, on_row=again.append)
    assert sorted(r['key'] for r in again) == sorted(lost)
    assert json.dumps(rerun, sort_keys=True) == json.dumps(rows, sort_keys=True)
    # the table as written, read back, against the values the map drew
    write_table(rows, tmp_path)
    with open(tmp_path / 'study.csv') as f:
        table = list(csv.DictReader(f))
    drawn = plot_xte_ratio(rows, tmp_path / 'xte_ratio.png')
    assert (tmp_path / 'xte_ratio.png').stat().st_size > 10_000
    by = {(r['point'], r['strategy']): r for r in table if not r['question']}
    for N, points in drawn.items():
        expected = sorted((float(ic['gain_ratio']), float(ic['tau_ratio']),
                           float(ic['xte_rms_m']) / float(by[(i, 'mbdr')]['xte_rms_m']))
                          for (i, s_), ic in by.items() if s_ == 'ic' and int(ic['N']) == N)
        np.testing.assert_allclose(sorted(map(tuple, points)), expected, rtol=1e-12)
    # and the energy map: the median share of the total energy saved against the same draw's fast loop
    fast = {int(r['point']): float(r['total_energy_J']) for r in table
            if not r['question'] and r['strategy'] == 'fast'}
    drawn = plot_energy(rows, tmp_path / 'energy.png')
    for strategy in ('ic', 'mbdr'):
        for N, value in zip(*drawn[strategy]['total_saved'], strict=True):
            saved = [1 - float(r['total_energy_J']) / fast[int(r['point'])] for r in table
                     if not r['question'] and r['strategy'] == strategy and int(r['N']) == N]
            assert value == pytest.approx(np.median(saved), rel=1e-12)
    import pyarrow.parquet as pq
    assert json.dumps(pq.read_table(tmp_path / 'study.parquet').to_pylist()) == json.dumps(rows)   # NaN too


def test_the_report_solves_the_sensor_share_of_the_papers_power_cut(tmp_path):
    base = {'question': 'q2', 'point': 0, 'gain_ratio': 1.0, 'tau_ratio': 1.0, 'loss': 0.0,
            'disturbance': 0.0, 'saturation': True, 'xte_rms_m': 0.01}
    rows = [{**base, 'strategy': 'mbdr', 'N': 1, 'motor_energy_J': 700.0, 'sensor_energy_J': 10.0},
            {**base, 'strategy': 'mbdr', 'N': 3, 'motor_energy_J': 700.0, 'sensor_energy_J': 4.0}]
    text = write_report(rows, tmp_path, 'q').read_text()
    # 1 - (700 + 4c) / (700 + 10c) = 0.27  =>  c = 0.27 * 700 / (0.73 * 10 - 4)
    c = PAPER_POWER_CUT * 700 / ((1 - PAPER_POWER_CUT) * 10 - 4)
    share = 10 * c / (700 + 10 * c)
    assert math.isclose(1 - (700 + 4 * c) / (700 + 10 * c), PAPER_POWER_CUT)
    assert f'draw {100 * share:.0f} % of the robot' in text and np.isfinite(share)


def test_the_command_refuses_a_missing_study_file_with_one_line(tmp_path, capsys):
    from dr_ugv_experiments.cli import main
    assert main(['study', str(tmp_path / 'absent.yaml'), '--out', str(tmp_path / 'out')]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('dr-ugv study: ') and 'absent.yaml' in err[0]
    assert not (tmp_path / 'out').exists()



def test_the_radius_per_fast_period_is_the_slowest_pole_of_the_loop_at_t(small, tmp_path):
    """With a perfect model IC's lifted loop over N T has the fast loop's poles and the model's, each to the
    N-th power (lifting): its radius per period is the largest of them at T, whatever N."""
    import control as ct

    from dr_ugv_control.synthesis import design
    exact = {'gain_ratio': [1.0, 1.0], 'tau_ratio': [1.0, 1.0], 'N': [4, 4], 'loss': [0.0, 0.0],
             'disturbance': [0.0, 0.0], 'saturation': [True]}
    s = study(small, samples=1, axes=exact)
    ic = next(p for p in s.points if p.strategy == 'ic' and not p.question)
    scn = s.scenario(ic)
    row = evaluate(scn)
    d = design(scn.loops['left'])
    slowest = max(np.abs(ct.feedback(d.GR * d.plant_T, 1).poles()).max(), np.abs(d.model_T.poles()).max())
    assert row['spectral_radius_per_period'] == pytest.approx(slowest, rel=1e-9)
    assert row['spectral_radius'] == pytest.approx(slowest ** 4, rel=1e-9)
    drawn = plot_stability([{**row, 'question': '', 'strategy': 'ic', 'N': 4}], tmp_path / 'stability.png')
    np.testing.assert_allclose(drawn['ic'], [[4, row['spectral_radius'], row['spectral_radius_per_period']]])


def _draw(point, xte_ic, goal_ic, xte_mb, goal_mb, progress=(1.0, 1.0)):
    base = {'question': '', 'point': point, 'N': 3, 'gain_ratio': 1.5, 'tau_ratio': 1.0, 'loss': 0.2,
            'disturbance': 0.5, 'saturation': True, 'stable': True, 'time_saturated_s': 0.0,
            'total_energy_J': 1.0, 'sensor_energy_J': 0.1}
    return [{**base, 'strategy': 'ic', 'xte_rms_m': xte_ic, 'goal_reached': goal_ic,
             'path_progress': progress[0]},
            {**base, 'strategy': 'mbdr', 'xte_rms_m': xte_mb, 'goal_reached': goal_mb,
             'path_progress': progress[1]}]


def test_a_draw_is_judged_like_for_like_and_the_headline_counts_only_draws_both_finish(tmp_path):
    """Both reach the goal: the smaller error wins; one fails: it loses, whatever its error (a run that
    stopped early has a small one); both fail: no verdict. The headline's interval is Wilson's: for 8 of
    10 it is 49.0-94.3 % (the textbook value)."""
    ic, mb = _draw(0, 0.02, True, 0.01, True)
    assert verdict(ic, mb) == (BOTH, 'mbdr')
    assert verdict(*_draw(0, 0.001, False, 0.5, True)) == (IC_FAILED, 'mbdr')
    assert verdict(*_draw(0, 0.5, True, 0.001, False)) == (MBDR_FAILED, 'ic')
    assert verdict(*_draw(0, 0.5, False, 0.001, False)) == (NEITHER, None)
    share, lo, hi = win_rate(8, 10)
    assert (share, round(lo, 3), round(hi, 3)) == (0.8, 0.49, 0.943)
    rows = []
    for i in range(8):                                    # both finish, MBDR better
        rows += _draw(i, 0.02, True, 0.01, True)
    for i in range(8, 10):                                # both finish, IC better
        rows += _draw(i, 0.01, True, 0.02, True)
    for i in range(10, 13):                               # MBDR stops early with a small error: IC wins
        rows += _draw(i, 0.5, True, 0.001, False)
    rows += _draw(13, 0.5, False, 0.6, False, progress=(0.4, 0.7))
    text = write_report(rows, tmp_path, 'verdicts').read_text()
    assert '| any values | 14 | 80 % (49–94 %) of 10 | 0 | 3 | 1 |' in text
    assert ('Where both reach the goal (10 draws), MBDR tracks better in 80 % of them (95 % interval '
            '49–94 %).') in text
    assert 'missed by IC in 1 and by MBDR in 4 of 14 draws' in text
    assert 'IC gets 40 % of the way along the path and MBDR 70 %' in text


def test_a_factorial_study_draws_every_combination_with_the_conditions_off_exactly_nominal(small):
    s = study(small, sampling='factorial', factors=['losses', 'disturbance', 'model_error'], samples=4,
              axes={'gain_ratio': [0.5, 2.0], 'tau_ratio': [0.5, 2.0], 'N': [1, 3], 'loss': [0.05, 0.4],
                    'disturbance': [0.1, 1.5], 'saturation': [True, False]})
    draws = [p.values for p in s.points if not p.question and p.strategy == 'ic']
    cells = [(los, dis, mod) for los in (False, True) for dis in (False, True) for mod in (False, True)]
    assert len(draws) == 8 * 4
    # a servo of 0.1276 rad/s per V at 11.1 V, the path's wheels at 0.03 m/s / 0.035 m (conftest's H)
    reach = 0.1276 * 11.1 - 0.03 / 0.035
    for i, (los, dis, mod) in enumerate(cells):
        flags = zip(('losses', 'disturbance', 'model_error'), (los, dis, mod), strict=True)
        names = [f for f, on in flags if on]
        for v in draws[4 * i:4 * i + 4]:
            assert v['cell'] == ('+'.join(names) or 'nominal')
            assert (0.05 <= v['loss'] <= 0.4) if los else v['loss'] == 0.0
            assert (0.1 <= v['disturbance'] <= 1.5) if dis else v['disturbance'] == 0.0
            assert (v['gain_ratio'], v['tau_ratio']) != (1.0, 1.0) if mod else \
                (v['gain_ratio'], v['tau_ratio']) == (1.0, 1.0)
            assert v['regime'] == ('saturated' if v['saturation'] and v['disturbance'] > reach else 'linear')
    scn = s.scenario(next(p for p in s.points if p.values['cell'] == 'nominal' and p.strategy == 'mbdr'))
    assert scn.sensor.p_loss == 0.0 and scn.disturbance.amplitude == 0.0
    assert scn.loops['left'].model.num[0][0][-1] == pytest.approx(0.1276)
    for change in ({'factors': ['losses', 'weather']}, {'factors': []}, {'factors': ['losses', 'losses']}):
        with pytest.raises(StudyError) as err:
            study(small, sampling='factorial', **change)
        assert err.value.key == 'factors'
    with pytest.raises(StudyError) as err:
        study(small, factors=['losses'])                  # a factor list is for the factorial design
    assert err.value.key == 'factors'


def test_the_factorial_effects_are_the_contrasts_of_the_cells_win_rates():
    """A 2 x 2 design with known win rates per cell (MBDR wins 2 of 4, 3 of 4, 2 of 4, 4 of 4 in cells
    (off, off), (on, off), (off, on), (on, on)): main effects and interaction by hand, in points."""
    wins = {('', ): 2, ('losses',): 3, ('disturbance',): 2, ('losses', 'disturbance'): 4}
    pairs, k = [], 0
    for on, n in wins.items():
        for j in range(4):
            ic, mb = _draw(k, 0.02, True, 0.01 if j < n else 0.03, True)
            cell = '+'.join(f for f in on if f) or 'nominal'
            pairs.append(({**ic, 'cell': cell}, {**mb, 'cell': cell}))
            k += 1
    effects = factorial_effects(pairs, ['losses', 'disturbance'], reps=200)
    p = {c: n / 4 for c, n in wins.items()}
    losses = ((p[('losses',)] + p[('losses', 'disturbance')]) - (p[('',)] + p[('disturbance',)])) / 2
    dist = ((p[('disturbance',)] + p[('losses', 'disturbance')]) - (p[('',)] + p[('losses',)])) / 2
    both = ((p[('',)] + p[('losses', 'disturbance')]) - (p[('losses',)] + p[('disturbance',)])) / 2
    for term, want in ((('losses',), losses), (('disturbance',), dist), (('losses', 'disturbance'), both)):
        e, lo, hi = effects[term]
        assert e == pytest.approx(100 * want) and lo <= e <= hi
    assert factorial_effects(pairs, ['losses', 'disturbance'], reps=200) == effects      # seeded
    assert all(math.isnan(e) for e, _, _ in factorial_effects(pairs[:4], ['losses', 'disturbance']).values())


def test_the_unmodelled_axes_give_both_real_servos_what_the_model_lacks_and_nothing_when_off(small):
    s = study(small, sampling='grid', axes={'delay': [0, 3], 'lag_ratio': [0.0, 0.4], 'N': [4]})
    draws = [p for p in s.points if not p.question and p.strategy == 'mbdr']
    assert sorted((p.values['delay'], p.values['lag_ratio']) for p in draws) == [
        (0, 0.0), (0, 0.4), (3, 0.0), (3, 0.4)]
    for p in draws:
        scn = s.scenario(p)
        for w in ('left', 'right'):
            assert scn.servos[w].lag == pytest.approx(p.values['lag_ratio'] * 0.1235)
            assert scn.servos[w].delay == p.values['delay']
        # the model stays first order; the analysed real plant has the delay's poles at z = 0
        assert len(scn.loops['left'].model.den[0][0]) == 2
        poles = design(scn.loops['left']).plant_T.poles()
        assert sum(abs(z) < 1e-12 for z in poles) == p.values['delay']
    off = next(p for p in draws if (p.values['delay'], p.values['lag_ratio']) == (0, 0.0))
    plain = next(p for p in study(small, sampling='grid', axes={'N': [4]}).points
                 if not p.question and p.strategy == 'mbdr')
    assert s.scenario(off).to_yaml() == study(small).scenario(plain).to_yaml()   # the base's servo, unchanged
    f = study(small, sampling='factorial', factors=['unmodelled'], samples=3,
              axes={'delay': [1, 2, 3], 'lag_ratio': [0.1, 0.5], 'N': [2]})
    for p in f.points:
        if not p.question:
            v = p.values
            assert (v['delay'], v['lag_ratio']) == (0, 0.0) if v['cell'] == 'nominal' else \
                v['delay'] in (1, 2, 3) and 0.1 <= v['lag_ratio'] <= 0.5
    with pytest.raises(StudyError) as err:
        study(small, axes={'lag_ratio': [0.0, 0.7]})          # the extra pole is the fast one
    assert err.value.key == 'axes.lag_ratio'


def test_the_papers_examples_sit_on_the_map_where_their_loop_files_put_them():
    # Example 2's real plant is 0.13 / (z^3 (z - 0.92)) against the model 0.15 / (z - 0.9): three periods
    # of delay, no extra pole; Example 1's differs by a slow pole-zero pair: neither (paper, sec. 6)
    assert example_coordinates() == {'example1': (0, 0.0), 'example2': (3, 0.0)}


def _loop_draw(point, N, delay, lag, peaks, margins, stable=(True, True), xte=(0.01, 0.01)):
    base = {'question': '', 'point': point, 'N': N, 'delay': delay, 'lag_ratio': lag, 'goal_reached': True,
            'gain_ratio': 1.0, 'tau_ratio': 1.0, 'loss': 0.0, 'disturbance': 0.0, 'saturation': True,
            'time_saturated_s': 0.0, 'total_energy_J': 1.0, 'sensor_energy_J': 0.1, 'path_progress': 1.0}
    return [{**base, 'strategy': s, 'sensitivity_peak_dB': peaks[j], 'qft_margin_ok': margins[j],
             'stable': stable[j], 'xte_rms_m': xte[j]} for j, s in enumerate(('ic', 'mbdr'))]


def test_the_unmodelled_map_and_report_say_where_the_margin_verdict_flips_towards_ic(tmp_path):
    """At N = 4 IC alone keeps the QFT margin from delay 2 to the map's largest, 3; at N = 2 IC alone keeps it
    at delay 1 but neither does at 2: no flip there. The map draws each draw's peak gap."""
    rows = []
    for d, (ic_ok, mb_ok) in enumerate([(True, True), (True, True), (True, False), (True, False)]):
        rows += _loop_draw(2 * d, 4, d, 0.0, (1.0 + d, 2.0 + 3 * d), (ic_ok, mb_ok))
    for d, (ic_ok, mb_ok) in enumerate([(True, True), (True, False), (False, False), (False, False)]):
        rows += _loop_draw(2 * d + 1, 2, d, 0.0, (2.0, 9.0), (ic_ok, mb_ok), stable=(True, d < 3),
                           xte=(0.01, 0.02))
    drawn = plot_unmodelled(rows, tmp_path / 'unmodelled.png')
    np.testing.assert_allclose(drawn[4], [[d, 0.0, 1.0 + 2 * d] for d in range(4)])
    text = write_report(rows, tmp_path, 'unmodelled').read_text()
    assert 'N = 2, extra pole 0 τ: nowhere; N = 4, extra pole 0 τ: from a delay of 2 on.' in text
    assert '| 3 | 2 / 9† dB; IC 2.00× |' in text              # MBDR unstable at delay 3, IC tracks 2x better
    assert '| 2 | 3✓ / 8 dB; equal |' in text
