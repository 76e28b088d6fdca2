"""Bad input, second round (issue 24): the cases of each class closed here, each against what it did
before (a traceback, a file outside its folder, a ZeroDivisionError)."""
import re

import pytest
import yaml

from dr_ugv_experiments.cli import main
from dr_ugv_experiments.scenario import ScenarioError, grid
from dr_ugv_experiments.study.outputs import write_report
from dr_ugv_experiments.study.spec import StudyError, parse_study

from conftest import small_h


@pytest.fixture
def scenario(tmp_path):
    return small_h(tmp_path, name='small')


@pytest.mark.parametrize('key,value', [('strategies', 'mbdr'), ('N', 3), ('strategies', []), ('N', None)])
def test_a_compare_list_given_as_something_else_is_named_with_its_key(scenario, key, value):
    scn = scenario(compare={'strategies': ['ic'], 'N': [3], key: value})
    with pytest.raises(ScenarioError, match=re.escape(f'compare.{key}: a non-empty list, got {value!r}')):
        grid(scn)


@pytest.mark.parametrize('name', ['..', '../escape', 'a/b', '.hidden', '', 7])
def test_a_study_name_that_is_not_a_plain_name_is_refused(tmp_path, name):
    small_h(tmp_path, name='small')
    data = {'name': name, 'scenario': 'small.yaml', 'sampling': 'random', 'samples': 2, 'seed': 1,
            'strategies': ['ic'], 'axes': {'N': [1, 3]}}
    with pytest.raises(StudyError, match='name: must be a plain name'):
        parse_study(data, str(tmp_path / 'x.yaml'), base=tmp_path)


@pytest.mark.parametrize('address', ['not a url', 'tcp//host:1', 'http://host:8786', 'tcp://'])
def test_a_scheduler_address_that_is_not_one_is_refused_before_any_work(tmp_path, capsys, address):
    with pytest.raises(SystemExit) as exit_:
        main(['study', '--scheduler', address, '--out', str(tmp_path / 'out')])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith(f'{address!r} is not a Dask scheduler address (tcp://host:port)')
    assert not (tmp_path / 'out').exists()


def test_an_exact_track_gives_a_report_without_a_division_by_zero(tmp_path):
    base = {'gain_ratio': 1.0, 'tau_ratio': 1.0, 'loss': 0.0, 'disturbance': 2.0, 'N': 3,
            'goal_reached': True, 'time_saturated_s': 0.0, 'motor_energy_J': 1.0, 'sensor_energy_J': 1.0,
            'total_energy_J': 2.0}
    rows = [{**base, 'question': 'q1', 'point': 0, 'saturation': False, 'strategy': s, 'xte_rms_m': 0.0}
            for s in ('ic', 'mbdr', 'fast')]
    rows += [{**base, 'question': '', 'point': 1, 'saturation': True, 'strategy': s, 'xte_rms_m': 0.0}
             for s in ('ic', 'mbdr', 'fast')]
    text = write_report(rows, tmp_path, 'exact').read_text()
    assert 'has no ratio to (one of them is 0)' in text
    assert 'nan' not in text


def test_a_controllers_file_that_cannot_be_written_is_named_and_nothing_half_written_stays(tmp_path,
                                                                                        capsys):
    from dr_ugv_base.share import resolve
    loop = str(resolve('package://dr_ugv_control/loops/ugv.yaml'))
    assert main(['design', loop, '--controllers-out', '/dev/full']) == 1
    assert capsys.readouterr().err.strip() == 'dr-ugv design: /dev/full: No space left on device'
    out = tmp_path / 'c.yaml'
    assert main(['design', loop, '--controllers-out', str(out)]) == 0
    assert yaml.safe_load(out.read_text())['N'] == 3 and [p.name for p in tmp_path.iterdir()] == ['c.yaml']


def test_a_computation_that_overflows_ends_in_one_line_naming_the_file_not_a_warning(tmp_path, capsys,
                                                                                      monkeypatch):
    """numpy's overflow inside a command (here forced in the design of a valid loop, and in the simulation
    after it): one line naming the file for the design, one line saying what for the other; no
    RuntimeWarning printed, no traceback, no nan in an output."""
    import numpy as np

    from dr_ugv_base.share import resolve
    from dr_ugv_control import simulate, synthesis
    loop = str(resolve('package://dr_ugv_control/loops/ugv.yaml'))
    real = synthesis._design

    def overflowing(spec):
        np.float64(1e308) * np.float64(10)      # numpy warns (overflow) and gives inf
        return real(spec)
    monkeypatch.setattr(synthesis, '_design', overflowing)
    monkeypatch.setattr(synthesis, '_DESIGNS', type(synthesis._DESIGNS)())      # none made before here
    assert main(['design', loop]) == 1
    out, err = capsys.readouterr()
    assert out == '' and err.count('\n') == 1
    assert err.startswith(f'dr-ugv design: {loop}: the design is numerically singular (overflow encountered')
    monkeypatch.setattr(synthesis, '_design', real)
    real_sim = simulate.simulate

    def overflowing_sim(*args, **kwargs):
        np.exp(np.float64(1e3))
        return real_sim(*args, **kwargs)
    monkeypatch.setattr(simulate, 'simulate', overflowing_sim)
    assert main(['simulate', loop, '--strategy', 'mbdr', '--steps', '10', '--json']) == 1
    out, err = capsys.readouterr()
    assert out == '' and err.count('\n') == 1 and 'RuntimeWarning' not in err
    assert err.startswith('dr-ugv simulate: a computation left the finite numbers (overflow encountered in '
                          'exp)')


def test_an_integer_no_float_holds_is_refused_where_the_range_is_open_to_infinity(tmp_path):
    """The battery clip's range is (0, inf] V (inf: off); an integer of 400 digits is in it, and is no float:
    it ended in numpy's OverflowError inside a run. Found by test_input_properties."""
    from dr_ugv_sim.servo import ServoParams
    with pytest.raises(ValueError, match=r'^saturation must be a finite number, got an integer of about 401 '
                                         r'digits$'):
        ServoParams(saturation=10 ** 400)
    assert ServoParams(saturation=float('inf')).saturation == float('inf')
