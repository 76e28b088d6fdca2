"""Scenario files: validation with one-line errors, the compare grid, and the offline run."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from dr_ugv_experiments.offline import run_offline
from dr_ugv_experiments.scenario import ScenarioError, grid, load_scenario, parse_scenario

SCENARIO = Path(__file__).resolve().parents[2] / 'src' / 'dr_ugv_bringup' / 'scenarios' / 'h_path.yaml'


@pytest.fixture(scope='module')
def data():
    return yaml.safe_load(SCENARIO.read_text())


def parse(data, **changes):
    return parse_scenario({**data, **changes}, 'h.yaml', base=SCENARIO.parent)


def test_default_scenario_is_the_papers_ugv(data):
    s = load_scenario(SCENARIO)
    assert (s.T, s.N, s.strategy) == (0.1, 3, 'mbdr')
    assert s.path.length == pytest.approx(6.0)
    assert s.loops['left'].model.poles()[0] == pytest.approx(-5.0)        # 0.2/(0.2 s + 1)
    assert s.loops['left'].plant.poles()[0] == pytest.approx(-1 / 0.1235)  # eq. 12
    assert s.sensor.N == 3 and s.pursuit.wheel_radius == s.geometry.wheel_radius


def test_compare_grid_is_cases_times_strategies_times_n(data):
    runs = grid(load_scenario(SCENARIO))
    spec = data['compare']
    assert len(runs) == len(spec['cases']) * len(spec['strategies']) * len(spec['N'])
    names = [name for name, _ in runs]
    assert len(set(names)) == len(names) and 'mismatch_ic_N3' in names
    run = dict(runs)['mismatch-disturbance_mbdr_N1']
    assert (run.strategy, run.N, run.disturbance.amplitude) == ('mbdr', 1, 2.0)


@pytest.mark.parametrize('changes, key, message', [
    ({'strategy': 'pid'}, 'strategy', 'must be one of'),
    ({'N': 0}, 'N', 'must be an integer in [1, 1000]'),
    ({'T': -1}, 'T', 'the fast period must be in'),
    ({'duration_limit': 0}, 'duration_limit', 'must be a number of seconds in (0, 1e+07]'),
    ({'duration_limit': float('inf')}, 'duration_limit', 'must be a number of seconds in (0, 1e+07]'),
    ({'duration_limit': 2e7}, 'duration_limit', 'must be a number of seconds in (0, 1e+07]'),
    ({'seed': 2**31}, 'seed', 'must be an integer in [0, 2147483647]'),
    ({'N': 1001}, 'N', 'must be an integer in [1, 1000]'),
    ({'T': 11}, 'T', 'the fast period must be in [0.0001, 10] s'),
    ({'path': 'nowhere.yaml'}, 'path', 'cannot read'),
    ({'servo': {'left': {'gain': -1}}}, 'servo.left.gain', 'gain must be'),
    ({'servo': {'left': {'gian': 1}}}, 'servo.left.gian', 'unknown key'),
    ({'servo': {'left': {'gain': 200}}}, 'servo.left.gain', 'gain must be in (0, 100] rad/s per V'),
    ({'pursuit': {'lookahead_dist': 2e3}}, 'pursuit.lookahead_dist', 'lookahead_dist must be in (0, 1000]'),
    ({'pursuit': {'lookahead': 0.2}}, 'pursuit.lookahead', 'unknown key'),
    ({'sensor': {'kind': 'random', 'p_loss': 0.9995}}, 'sensor.p_loss', 'p_loss must be in [0, 0.999]'),
    ({'sensor': {'kind': 'sometimes'}}, 'sensor', ''),
    ({'pursuit': {'desired_linear_vel': 5.0}}, 'pursuit.desired_linear_vel', 'wheel_speed_limit'),
    ({'actuator': {'saturation': -1}}, 'actuator.saturation', 'saturation must be in'),
    ({'actuator': {'saturation': -1}, 'servo': {'right': {'saturation': 5}}}, 'actuator.saturation', ''),
    ({'actuator': {'saturation': 5}, 'servo': {'right': {'saturation': -1}}}, 'servo.right.saturation', ''),
    ({'actuator': {'x': 5}}, 'actuator.x', 'unknown key'),
    ({'model': {'num': [1, 2], 'den': [1, 1]}}, 'model', 'must be strictly proper'),
    ({'controller': {'kind': 'pid', 'Kp': 'six', 'Ti': 1}}, 'controller.Kp', ''),
    ({'disturbance': {'amplitude': 1, 'acts_on': 'wheels'}}, 'disturbance.acts_on', 'acts_on must be'),
    ({'colour': 'red'}, 'colour', 'unknown key'),
])
def test_bad_scenarios_are_refused_naming_the_key(data, changes, key, message):
    with pytest.raises(ScenarioError) as info:
        parse(data, **changes)
    err = info.value
    assert (err.source, err.key) == ('h.yaml', key) and message in err.message
    assert str(err) == f'h.yaml: {key}: {err.message}' and '\n' not in str(err)


def test_a_bad_compare_list_is_blamed_on_the_list_not_on_a_case(data):
    with pytest.raises(ScenarioError) as info:
        grid(parse(data, compare={'strategies': ['mbdr'], 'N': [0], 'cases': {'a': {}}}))
    assert info.value.key == 'compare.N'
    with pytest.raises(ScenarioError) as info:
        grid(parse(data, compare={'strategies': ['mbdr'], 'N': [3], 'cases': {'a': {'T': -1}}}))
    assert info.value.key == 'compare.cases.a.T'


def test_offline_run_reaches_the_goal_and_n3_costs_a_third_of_the_sensor_samples(data):
    runs = {N: run_offline(parse(data, strategy='mbdr', N=N)) for N in (1, 3)}
    for run in runs.values():
        assert run.goal_reached
        assert np.all(np.diff(run.t) > 0)
    samples = {N: int(run.sampled.sum()) for N, run in runs.items()}
    assert samples[1] == len(runs[1].t)
    assert samples[3] == len(range(0, len(runs[3].t), 3))
    for N, run in runs.items():      # the gate's energy model, by hand
        assert run.sensor_energy == pytest.approx(0.01 * run.t[-1] + 3.9e-3 * samples[N])


def test_offline_ic_equals_fast_with_a_perfect_model_at_n1(data):
    ic, fast = (run_offline(parse(data, strategy=s, N=1, model='plant')) for s in ('ic', 'fast'))
    np.testing.assert_array_equal(ic.command, fast.command)
    np.testing.assert_array_equal(ic.pose, fast.pose)
