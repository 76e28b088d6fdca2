"""The robustness study (dr_ugv_experiments.study): its points, a small study end to end on a local Dask
cluster against the points computed one by one, resume after an interruption, maps equal to the table."""
import csv
import json
import math

import numpy as np
import pytest

from dr_ugv_experiments.study.engine import run_study
from dr_ugv_experiments.study.evaluate import evaluate
from dr_ugv_experiments.study.outputs import (
    PAPER_POWER_CUT,
    plot_energy,
    plot_xte_ratio,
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

