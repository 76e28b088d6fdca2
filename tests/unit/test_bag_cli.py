"""`dr-ugv bag report` and `dr-ugv bag salvage` from the command line, on hand-made run bags."""
import json

import numpy as np
import pytest
from runbags import write_run

from dr_ugv_experiments.cli import main

LINE = np.array([[0.0, 0.0], [6.0, 0.0]])   # a constant offset is then the exact cross-track error
REQUIRED = {'bag', 'strategy', 'N', 'goal_reached', 'completion_time_s', 'xte_rms_m', 'xte_mean_abs_m',
            'xte_p95_m', 'xte_max_m', 'heading_rms_rad', 'sensor_samples', 'sensor_energy_J',
            'motor_energy_J', 'total_energy_J'}


@pytest.fixture
def bags(tmp_path):
    a, b = tmp_path / 'a', tmp_path / 'b'
    write_run(a, LINE, duration_s=8.0, offset=lambda t: 0.02, N=1)
    write_run(b, LINE, duration_s=8.0, offset=lambda t: 0.04, N=3)
    return a, b


def test_report_json_has_the_contract_keys_and_the_known_cross_track_error(bags, capsys):
    assert main(['bag', 'report', *map(str, bags), '--json']) == 0
    runs = json.loads(capsys.readouterr().out)['runs']
    assert [r['N'] for r in runs] == [1, 3]
    for run, offset in zip(runs, (0.02, 0.04), strict=True):
        assert REQUIRED <= set(run)
        assert run['xte_rms_m'] == pytest.approx(offset, abs=1e-6)   # a constant lateral offset
        assert run['xte_max_m'] == pytest.approx(offset, abs=1e-6)


def test_table_csv_and_plots(bags, tmp_path, capsys):
    csv, plots = tmp_path / 'r.csv', tmp_path / 'plots'
    assert main(['bag', 'report', *map(str, bags), '--csv', str(csv), '--plot', str(plots)]) == 0
    table = capsys.readouterr().out
    assert 'xte_rms_m' in table and '+100' in table            # b doubles a's cross-track error
    assert csv.read_text().count('\n') >= 3
    assert sorted(p.suffix for p in plots.iterdir()) == ['.png'] * 3


def test_a_bad_bag_gets_one_line_and_the_others_are_still_reported(bags, tmp_path, capsys):
    missing = tmp_path / 'nope'
    assert main(['bag', 'report', str(missing), str(bags[0]), '--json']) == 1
    out = capsys.readouterr()
    assert len(json.loads(out.out)['runs']) == 1
    assert out.err.count('\n') == 1 and str(missing) in out.err


def test_salvage_of_a_healthy_bag_keeps_every_message(bags, tmp_path, capsys):
    assert main(['bag', 'salvage', str(bags[0]), '--out', str(tmp_path / 'copy')]) == 0
    saved = int(capsys.readouterr().out.split()[1])
    main(['bag', 'report', str(tmp_path / 'copy'), '--json'])
    assert saved > 0 and json.loads(capsys.readouterr().out)['runs'][0]['xte_rms_m'] == pytest.approx(0.02)


def test_salvage_onto_a_folder_that_holds_files_is_one_line_and_writes_nothing(bags, capsys):
    before = sorted(p.name for p in bags[1].iterdir())
    assert main(['bag', 'salvage', str(bags[0]), '--out', str(bags[1])]) == 1
    assert capsys.readouterr().err == f'dr-ugv bag salvage: {bags[1]}: bag folder exists and is not empty\n'
    assert sorted(p.name for p in bags[1].iterdir()) == before


def test_a_baseline_out_of_range_is_refused_not_replaced(bags, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(['bag', 'report', *map(str, bags), '--baseline', '99'])
    assert exit_.value.code == 2
    assert '--baseline 99: out of range (the runs are 0 to 1)' in capsys.readouterr().err


def test_compare_bags_finds_a_changed_message_and_accepts_an_identical_run(tmp_path):
    from dr_ugv_bag.comparison import compare_bags
    for name, offset in (('a', 0.02), ('b', 0.02), ('c', 0.021)):
        write_run(tmp_path / name, LINE, duration_s=3.0, offset=lambda t, o=offset: o)
    assert compare_bags(tmp_path / 'a', tmp_path / 'b') == []
    problems = compare_bags(tmp_path / 'a', tmp_path / 'c')
    assert any(p.startswith('/odom: message 0 differs') for p in problems)
    assert not any(p.startswith('/joint_states') for p in problems)
