"""Every input file, valid or broken, ends in a result or in one line (property-based, hypothesis).

Loop files go through the command line (`dr-ugv design` and `dr-ugv simulate`, in process): exit 0 with a
well-formed result, or exit 1 with one line on stderr naming the file, never an exception; scenario files
through their validator: a Scenario, or one ScenarioError line. Each example has a time bound."""
import json
import math
from pathlib import Path

import numpy as np
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from dr_ugv_experiments.cli import main
from dr_ugv_experiments.scenario import ScenarioError, grid, parse_scenario

from conftest import ROOT

SCENARIO = ROOT / 'src' / 'dr_ugv_bringup' / 'scenarios' / 'h_path.yaml'
BOUND = settings(max_examples=60, deadline=5000, suppress_health_check=[HealthCheck.function_scoped_fixture])

# numbers as a user might write them, including the extremes and the wrong types
# (the second round: subnormals, integers beyond any float, the largest floats)
numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                    st.sampled_from([0, 1e-300, 1e300, -1.0, 0.1, 0.12, 6, '0.1', None, True, 1e-320, 5e-324,
                                     -1e-315, 10**400, -10**30, 1e308, -1.7e308, 2**63]))
wild_tf = st.fixed_dictionaries({'num': st.one_of(st.lists(numbers, max_size=4), numbers),
                                 'den': st.one_of(st.lists(numbers, max_size=4), numbers)})
first_order = st.builds(lambda k, tau: {'num': [k], 'den': [tau, 1]}, st.floats(0.01, 10),
                        st.floats(0.01, 10))
second_order = st.builds(lambda k, a, b: {'num': [k], 'den': [1, a + b, a * b]}, st.floats(0.01, 10),
                         st.floats(0.05, 5), st.floats(0.05, 5))
pid = st.fixed_dictionaries({'kind': st.just('pid'), 'Kp': st.floats(-20, 20)}, optional={
    'Ti': st.one_of(st.floats(0.01, 10), st.just(math.inf)), 'Td': st.floats(0, 1),
    'Nd': st.one_of(st.floats(1, 100), st.just(math.inf))})
# a loop as a user writes one, then none to three of its keys replaced by anything at all
valid_loops = st.fixed_dictionaries(
    {'T': st.sampled_from([0.01, 0.05, 0.1, 0.5]), 'N': st.integers(1, 10),
     'plant': st.one_of(first_order, second_order), 'controller': pid},
    optional={'model': st.one_of(first_order, second_order),
              'mbdr': st.fixed_dictionaries({}, optional={
                  'variant': st.sampled_from(['model-matching', 'ripple-free']),
                  'resample': st.sampled_from(['log', 'hold'])})})
wild = st.dictionaries(st.sampled_from(['T', 'N', 'plant', 'model', 'controller', 'mbdr', 'extra']),
                       st.one_of(numbers, wild_tf, st.sampled_from([{'kind': 'pid'}, {'variant': 'x'}])),
                       max_size=3)
loops = st.builds(lambda loop, changes: {**loop, **changes}, valid_loops,
                  st.one_of(st.just({}), st.just({}), wild))


def run_cli(capsys, argv: list[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@BOUND
@given(loop=loops, strategy=st.sampled_from(['fast', 'ic', 'mbdr']))
def test_a_loop_file_gives_a_design_and_a_simulation_or_one_line(tmp_path_factory, capsys, loop, strategy):
    path = tmp_path_factory.mktemp('loop') / 'loop.yaml'
    path.write_text(yaml.safe_dump(loop))
    code, out, err = run_cli(capsys, ['design', str(path), '--json'])
    event(f'design exit {code}')
    if code == 0:
        design = json.loads(out)
        assert set(design) == {'GR', 'G1', 'G2'} and design['GR']['den'][0] == 1
    else:
        assert code == 1 and err.count('\n') == 1 and err.startswith(f'dr-ugv design: {path}: '), err
        return
    code, out, err = run_cli(capsys, ['simulate', str(path), '--strategy', strategy, '--steps', '30',
                                      '--json'])
    event(f'simulate exit {code}')
    if code == 0:
        y = json.loads(out)['y']
        assert len(y) == 30 and all(v is None or math.isfinite(v) for v in y)
    else:
        # only the MBDR pair can be missing from a loop that designs (the fast and IC loops always run)
        assert code == 1 and strategy == 'mbdr' and design['G2'] is None, err
        assert err.count('\n') == 1 and err.startswith(f'dr-ugv simulate: {path}: '), err


@BOUND
@given(changes=st.one_of(st.just({}), st.dictionaries(
    st.sampled_from(['T', 'N', 'strategy', 'duration_limit', 'seed', 'path', 'colour', 'controller', 'sensor',
                     'servo', 'disturbance', 'compare']),
    st.one_of(numbers, st.sampled_from([0.05, 2, 100.0, 5, 'mbdr', 'ic', 'nowhere.yaml', {}, [],
                                        {'left': {'gain': -1}}, {'left': {'gain': 0.2}}, {'N': [0]},
                                        {'N': [1, 2]}, {'kind': 'random', 'p_loss': 2},
                                        {'kind': 'random', 'p_loss': 0.2}])),
    max_size=2)))
def test_a_scenario_file_gives_a_scenario_or_one_line(changes):
    data = {**yaml.safe_load(SCENARIO.read_text()), **changes}
    try:
        runs = grid(parse_scenario(data, 'h.yaml', base=SCENARIO.parent))
    except ScenarioError as err:
        event('scenario refused')
        assert '\n' not in str(err) and str(err).startswith('h.yaml: ') and err.key is not None
        return
    for _, run in runs:
        assert run.T > 0 and 1 <= run.N <= 1000 and math.isfinite(run.duration_limit)
        assert Path(run.path_file).is_file()


# a path file as a user (or a hostile file) writes one: points or an H, any of its numbers extreme
path_files = st.one_of(
    st.builds(lambda pts: {'points': pts}, st.lists(st.lists(numbers, min_size=2, max_size=2), min_size=2,
                                                    max_size=5)),
    st.builds(lambda w, h, o: {'h_path': {'width': w, 'height': h, 'origin': o}}, numbers, numbers,
              st.lists(numbers, min_size=2, max_size=2)))


@BOUND
@given(data=path_files)
def test_a_path_file_gives_a_finite_path_or_one_line(tmp_path_factory, data):
    from dr_ugv_base.limits import MIN_SEGMENT_M, POSITION_M
    from dr_ugv_pursuit.path import PathFileError, load_path
    path = tmp_path_factory.mktemp('path') / 'p.yaml'
    path.write_text(yaml.safe_dump(data))
    try:
        polyline = load_path(path)
    except PathFileError as err:
        event('path refused')
        assert '\n' not in str(err) and str(err).startswith(f'{path}: ') and err.key
        return
    pts = polyline.points
    assert np.all(np.isfinite(pts)) and np.abs(pts).max() <= 3 * POSITION_M[1]
    assert math.isfinite(polyline.length) and np.diff(polyline.cumulative_length).min() >= MIN_SEGMENT_M


@BOUND
@given(amplitude=numbers, omega=numbers)
def test_a_simulation_of_any_given_signal_is_finite_or_one_line(capsys, amplitude, omega):
    from dr_ugv_base.share import resolve
    loop = str(resolve('package://dr_ugv_control/loops/ugv.yaml'))
    try:
        code, out, err = run_cli(capsys, ['simulate', loop, '--strategy', 'mbdr', '--steps', '20', '--json',
                                          f'--reference=step:{amplitude}',
                                          f'--disturbance={amplitude},{omega}'])
    except SystemExit as exit_:                   # argparse refused an argument, with its one line
        assert exit_.code == 2
        assert capsys.readouterr().err.strip().splitlines()[-1].startswith('dr-ugv simulate: error: --')
        return
    assert code == 0, err
    result = json.loads(out)
    assert all(math.isfinite(v) for key in ('y', 'u') for v in result[key])


def _numeric_leaves(data, key=()):
    """The key paths of every number in a scenario mapping (lists by index)."""
    if isinstance(data, dict):
        return [p for k, v in data.items() if k != 'compare' for p in _numeric_leaves(v, (*key, k))]
    if isinstance(data, list):
        return [p for i, v in enumerate(data) for p in _numeric_leaves(v, (*key, i))]
    return [key] if isinstance(data, int | float) and not isinstance(data, bool) else []


BASE = yaml.safe_load(SCENARIO.read_text())
LEAVES = _numeric_leaves(BASE) + [('servo', 'left', 'saturation'), ('actuator', 'resistance'),
                                  ('servo', 'right', 'back_emf'), ('pursuit', 'wheel_speed_limit'),
                                  ('pursuit', 'goal_tolerance'), ('pursuit', 'rotate_to_heading_angular_vel')]
PERIODS = 30


def _set(data: dict, key: tuple, value) -> dict:
    import copy
    data = copy.deepcopy(data)
    node = data
    for k in key[:-1]:
        node = node.setdefault(k, {})
    node[key[-1]] = value
    return data


@settings(max_examples=300, deadline=10000)
@given(key=st.sampled_from(LEAVES), value=numbers, other=st.sampled_from(LEAVES), value2=numbers)
def test_any_number_of_a_scenario_gives_a_finite_run_or_one_line(key, value, other, value2):
    """Two numbers of the shipped scenario (any of its numeric keys, and a few it leaves at their default)
    replaced by anything: the scenario is refused in one line naming a key, or its run (the offline runner,
    the nodes' own cores, for PERIODS periods) has every signal, energy and time finite."""
    from dr_ugv_experiments.offline import run_offline
    data = _set(_set(BASE, key, value), other, value2)
    try:
        scn = parse_scenario(data, 'h.yaml', base=SCENARIO.parent)
    except ScenarioError as err:
        event('refused')
        # the key: the one at fault; '' for a design the loop's numbers defeat together
        assert '\n' not in str(err) and str(err).startswith('h.yaml: ') and err.key is not None, err
        return
    event('accepted')
    run = run_offline(scn.with_overrides(duration_limit=min(scn.duration_limit, PERIODS * scn.T)))
    for name in ('t', 'pose', 'speed', 'measured', 'reference', 'command', 'current', 'voltage'):
        assert np.all(np.isfinite(getattr(run, name))), (name, key, value, other, value2)
    assert all(math.isfinite(v) for v in (run.motor_energy, run.sensor_energy, run.time_saturated,
                                          run.time_dead_zone)), (key, value, other, value2)


def _subtrees(data, key=()):
    """The key paths of every value of a mapping, nested ones included (lists by index)."""
    here = [key] if key else []
    if isinstance(data, dict):
        return here + [p for k, v in data.items() for p in _subtrees(v, (*key, k))]
    if isinstance(data, list):
        return here + [p for i, v in enumerate(data) for p in _subtrees(v, (*key, i))]
    return here


def _replaced(data, key: tuple, value):
    import copy
    data = copy.deepcopy(data)
    node = data
    for k in key[:-1]:
        node = node[k]
    node[key[-1]] = value
    return data


# a value of another shape than the one expected: a mapping, a list, a string, null, a bool, a number
wrong_shapes = st.sampled_from([{}, {'x': 1}, [], [1, 2], ['mbdr'], 'mbdr', '', None, True, 0, -1, 2.5,
                                [[0, 0], [1, 1]], {'num': [1], 'den': [1, 1]}])


@settings(max_examples=300, deadline=10000)
@given(key=st.sampled_from(_subtrees(BASE)), value=wrong_shapes)
def test_any_part_of_a_scenario_given_another_shape_is_named_with_its_key(key, value):
    """Any key of the shipped scenario, at any depth (compare included), given a value of another shape: a
    scenario and its grid, or one line that names the key given or one inside it."""
    data = _replaced(BASE, key, value)
    try:
        runs = grid(parse_scenario(data, 'h.yaml', base=SCENARIO.parent))
    except ScenarioError as err:
        event('refused')
        named = '.'.join(map(str, key[:2] if key[0] == 'compare' else key[:1]))
        assert '\n' not in str(err) and str(err).startswith('h.yaml: '), err
        # a loop the design refuses is named by the key that changes it (mbdr.variant for an unstable G2),
        # or by none when the numbers of several defeat it together
        loop_keys = ('T', 'N', 'model', 'controller', 'mbdr', 'servo', 'actuator')
        assert err.key.startswith(named) or key[0] in loop_keys and \
            err.key.split('.')[0] in ('', *loop_keys), (key, value, str(err))
        return
    event('accepted')
    assert runs and all(run.T > 0 for _, run in runs)


STUDY = ROOT / 'src' / 'dr_ugv_bringup' / 'studies' / 'paper_claim.yaml'
STUDY_DATA = yaml.safe_load(STUDY.read_text())


@settings(max_examples=200, deadline=10000)
@given(key=st.sampled_from(_subtrees(STUDY_DATA)), value=wrong_shapes)
def test_any_part_of_a_study_given_another_shape_is_named_with_its_key(key, value):
    """The same for the shipped study file: its points, or one line naming the key given (or one inside)."""
    from dr_ugv_experiments.study.spec import StudyError, parse_study
    try:
        study = parse_study(_replaced(STUDY_DATA, key, value), 'study.yaml', base=STUDY.parent)
    except StudyError as err:
        event('refused')
        named = '.'.join(map(str, key[:2] if key[0] == 'axes' else key[:1]))
        assert '\n' not in str(err) and str(err).startswith('study.yaml: '), err
        assert err.key.startswith(named), (key, value, str(err))
        return
    event('accepted')
    assert study.points and all(p.strategy for p in study.points)
