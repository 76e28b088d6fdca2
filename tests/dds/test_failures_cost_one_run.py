"""A failure costs one run, not the comparison: `scenario compare` reports the runs that finished beside one
error line for the one that failed and exits 1, with no traceback; a run whose graph stalls before period 0
is started once more on a fresh domain, its first bag kept aside, and the report says so. The faults are
injected at the runner's boundary (runner._run), the runs themselves are real."""
import json

import pytest
import yaml

from dr_ugv_experiments import runner
from dr_ugv_experiments.cli import main
from dr_ugv_experiments.parallel import run_all
from dr_ugv_experiments.runner import RunError, run_scenario

from conftest import small_h


def compare_scenario(folder):
    small_h(folder, name='small_h', duration_limit=8.0)
    data = yaml.safe_load((folder / 'small.yaml').read_text())
    data['compare'] = {'strategies': ['ic', 'mbdr'], 'N': [3], 'cases': {'a': {}, 'b': {'seed': 1}}}
    (folder / 'grid.yaml').write_text(yaml.safe_dump(data))
    return folder / 'grid.yaml'


def test_a_failed_run_is_reported_beside_the_others_which_finish(tmp_path, monkeypatch, capsys):
    real = runner._run

    def failing(scn, bag, *args):
        if bag.name == 'b_mbdr_N3':
            raise RunError('pure_pursuit exited with 1: injected fault (the bag ...: it holds the run up '
                           'to the fault, marked aborted)')
        return real(scn, bag, *args)
    monkeypatch.setattr(runner, '_run', failing)
    code = main(['scenario', 'compare', str(compare_scenario(tmp_path)), '--out', str(tmp_path / 'out'),
                 '--jobs', '1'])
    err = capsys.readouterr().err
    assert code == 1
    report = json.loads((tmp_path / 'out' / 'report.json').read_text())
    assert sorted(r['bag'].rsplit('/', 1)[1] for r in report['runs']) == ['a_ic_N3', 'a_mbdr_N3', 'b_ic_N3']
    assert all(r['complete'] for r in report['runs'])
    lines = [ln for ln in err.splitlines() if 'injected fault' in ln]
    assert lines[-1].startswith('dr-ugv scenario: b_mbdr_N3: pure_pursuit exited with 1: injected fault')
    assert 'Traceback' not in err


def test_a_compare_whose_every_run_fails_says_so_in_one_line(tmp_path, monkeypatch, capsys):
    def failing(scn, bag, *args):
        raise RunError(f'the lockstep graph stalled at period -1 for 30 s (the bag {bag}: injected)')
    monkeypatch.setattr(runner, '_run', failing)
    code = main(['scenario', 'compare', str(compare_scenario(tmp_path)), '--out', str(tmp_path / 'out'),
                 '--jobs', '1'])
    err = capsys.readouterr().err
    assert code == 1
    assert 'no run to report (4 failed)' in err and 'Traceback' not in err
    assert not (tmp_path / 'out' / 'report.json').exists()


def test_a_start_that_stalls_is_tried_once_more_on_a_fresh_domain(tmp_path, monkeypatch):
    real, domains = runner._run, []

    def stalls_once(scn, bag, *args):
        domains.append(args[-1].id)
        if len(domains) == 1:
            bag.mkdir()
            (bag / 'metadata.yaml').write_text('first attempt')
            bag.with_name(f'{bag.name}.diff_drive_sim.log').write_text('its log')
            raise RunError('the lockstep graph stalled at period -1 for 30 s', retry=True)
        return real(scn, bag, *args)
    monkeypatch.setattr(runner, '_run', stalls_once)
    scn = small_h(tmp_path, name='small_h', duration_limit=5.0)()
    result = run_scenario(scn, tmp_path / 'bag')
    assert len(domains) == 2 and domains[0] != domains[1]
    assert result.outcome == 'duration_limit' and 'stalled at period -1' in result.retried
    assert (tmp_path / 'bag.first-attempt' / 'metadata.yaml').read_text() == 'first attempt'
    assert (tmp_path / 'bag.first-attempt.diff_drive_sim.log').read_text() == 'its log'
    assert (tmp_path / 'bag' / 'metadata.yaml').is_file()


def test_a_node_that_fails_before_period_0_is_not_tried_again(tmp_path, monkeypatch):
    calls = []

    def node_fails(scn, bag, *args):
        calls.append(bag)
        raise RunError("pure_pursuit exited with 2: parameter 'path_file' ...", retry=False)
    monkeypatch.setattr(runner, '_run', node_fails)
    scn = small_h(tmp_path, name='small_h')()
    with pytest.raises(RunError, match='exited with 2'):
        run_scenario(scn, tmp_path / 'bag')
    assert len(calls) == 1


def test_on_dask_a_run_that_fails_costs_itself_and_dask_says_nothing_on_the_terminal(tmp_path, capfd):
    """Two runs side by side on the local cluster, one whose planner cannot read its path (exit 2): the
    other finishes, the failed one's result is its RunError, and Dask's messages go to the log file."""
    for folder in ('good', 'bad'):
        (tmp_path / folder).mkdir()
    good = small_h(tmp_path / 'good', name='small_h', duration_limit=5.0)()
    bad = small_h(tmp_path / 'bad', name='small_h', duration_limit=5.0)()
    bad.path_file.unlink()
    results = run_all([('good', good, tmp_path / 'out' / 'good'), ('bad', bad, tmp_path / 'out' / 'bad')], 2,
                      log=tmp_path / 'out' / 'dask.log')
    assert results[0].outcome == 'duration_limit'
    assert isinstance(results[1], RunError) and "pure_pursuit exited with 2" in str(results[1])
    terminal = capfd.readouterr()
    assert 'distributed' not in terminal.err and 'Traceback' not in terminal.err
    assert (tmp_path / 'out' / 'dask.log').is_file()
