"""The dr-ugv command line contract (design, simulate), in process and as the installed executable."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dr_ugv_base import share
from dr_ugv_control.loopfile import parse_loop
from dr_ugv_control.simulate import simulate
from dr_ugv_experiments.cli import main

from conftest import UGV

ROOT = Path(__file__).resolve().parents[2]
UGV_FILE = ROOT / 'src' / 'dr_ugv_control' / 'loops' / 'ugv.yaml'


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_design_json_contract(capsys):
    out = run_json(capsys, 'design', str(UGV_FILE), '--json')
    assert set(out) == {'GR', 'G1', 'G2'}
    for tf in out.values():
        assert set(tf) == {'num', 'den', 'dt'} and tf['den'][0] == 1
    np.testing.assert_allclose(out['GR']['num'], [6, -1], atol=1e-12)      # eq. 13
    assert out['G1']['dt'] == pytest.approx(0.3) and out['G2']['dt'] == pytest.approx(0.1)


def test_design_writes_the_controllers_file_a_node_runs(capsys, tmp_path):
    from dr_ugv_control.controllers import load_controllers
    from dr_ugv_control.loopfile import load_loop
    from dr_ugv_control.synthesis import design
    assert main(['design', str(UGV_FILE), '--controllers-out', str(tmp_path / 'c.yaml')]) == 0
    assert load_controllers(tmp_path / 'c.yaml') == design(load_loop(UGV_FILE)).controllers
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        main(['design', str(UGV_FILE), '--controllers-out', str(tmp_path / 'no' / 'c.yaml')])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert exit_.value.code == 2
    assert err.endswith(f"the folder {tmp_path / 'no'} does not exist (create it first)")


def test_simulate_json_is_the_simulator_with_the_disturbance(capsys):
    out = run_json(capsys, 'simulate', str(UGV_FILE), '--strategy', 'ic', '--steps', '40',
                   '--disturbance', '2,0.2', '--reference', 'step:0.5', '--json')
    t = np.arange(40) * 0.1
    ref = simulate(parse_loop(UGV), 'ic', 40, r=0.5, d=2 * np.sin(0.2 * t))
    np.testing.assert_allclose(out['t'], t)
    np.testing.assert_allclose(out['y'], ref.y, atol=1e-12)
    np.testing.assert_allclose(out['u'], ref.u, atol=1e-12)
    assert out['r'] == [0.5] * 40


def test_simulate_writes_a_plot(tmp_path, capsys):
    png = tmp_path / 'step.png'
    assert main(['simulate', str(UGV_FILE), '--strategy', 'mbdr', '--steps', '30', '--plot', str(png)]) == 0
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_bad_loop_file_gives_one_line_and_exit_1(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('T: 0.1\nN: 0\n')
    assert main(['design', str(bad)]) == 1
    err = capsys.readouterr().err.strip()
    assert err == f'dr-ugv design: {bad}: N: must be an integer in [1, 1000], got 0'


def test_bad_option_value_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(['simulate', str(UGV_FILE), '--strategy', 'mbdr', '--steps', '3', '--disturbance', '2'])
    assert info.value.code == 2
    assert '--disturbance' in capsys.readouterr().err


def test_colcon_installed_executable_runs():
    exe = share.executable('dr_ugv_experiments', 'dr-ugv')
    out = subprocess.run([str(exe), 'design', str(UGV_FILE), '--json'], capture_output=True, text=True,
                         check=True, timeout=60)
    assert json.loads(out.stdout)['GR']['den'] == [1.0, -1.0]


@pytest.mark.parametrize('argv', [['--help'], ['scenario', 'run', '--help'], ['simulate', 'x.yaml']])
def test_help_and_argument_errors_answer_without_the_heavy_imports(argv):
    """python-control takes over a second to import, rclpy and matplotlib a good part of one: help and an
    argument error must not wait for them."""
    code = ('import sys\nfrom dr_ugv_experiments.cli import main\ntry:\n    main(sys.argv[1:])\n'
            'except SystemExit:\n    pass\n'
            'print(sorted(m for m in ("rclpy", "scipy", "matplotlib", "control") if m in sys.modules))')
    out = subprocess.run([sys.executable, '-c', code, *argv], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip().splitlines()[-1] == '[]', out.stdout + out.stderr


@pytest.mark.parametrize('argv, message', [
    (['simulate', str(UGV_FILE), '--strategy', 'mbdr', '--steps', '100000000'], 'must be in [1, 1000000]'),
    (['simulate', str(UGV_FILE), '--strategy', 'mbdr', '--steps', '10', '--plot', '/nonexistent/x.png'],
     'the folder /nonexistent does not exist'),
    (['simulate', str(UGV_FILE), '--strategy', 'mbdr', '--steps', '10', '--disturbance', '-1,2'],
     "goes after '=', e.g. --disturbance=-1,2"),
    (['bag', 'report', 'b', '--csv', '/nonexistent/r.csv'], 'the folder /nonexistent does not exist'),
])
def test_bad_arguments_are_one_line_before_any_work(capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and message in err[-1] and 'Traceback' not in '\n'.join(err)


def test_a_negative_disturbance_after_the_equals_sign_runs(capsys):
    out = run_json(capsys, 'simulate', str(UGV_FILE), '--strategy', 'ic', '--steps', '30',
                   '--disturbance=-1,2', '--json')
    assert len(out['y']) == 30


def test_qft_of_a_large_n_is_refused_up_front_naming_the_limit(capsys, tmp_path):
    loop = tmp_path / 'n.yaml'
    loop.write_text(UGV_FILE.read_text().replace('N: 3', 'N: 51'))
    assert main(['qft', str(loop), '--mu', '0.6', '--delta-w0', '1.5']) == 1
    assert capsys.readouterr().err.strip() == (f'dr-ugv qft: {loop}: N: 51: the QFT analysis takes N <= 50 '
                                               '(its lifted loops lose precision beyond)')


def test_fast_runs_where_mbdr_cannot_and_mbdr_says_why(capsys, tmp_path):
    # an unstable, non-minimum-phase model: G2 (model-matching) is unstable; the fast loop needs no G2
    loop = tmp_path / 'nmp.yaml'
    loop.write_text('T: 0.1\nN: 2\nplant: {num: [-1, 1], den: [1, 3, 2]}\n'
                    'controller: {kind: pid, Kp: 0.5, Ti: 2}\n')
    out = run_json(capsys, 'simulate', str(loop), '--strategy', 'fast', '--steps', '20', '--json')
    assert len(out['u']) == 20
    assert main(['simulate', str(loop), '--strategy', 'mbdr', '--steps', '20']) == 1
    assert 'mbdr.variant: G2 (model-matching) has poles outside' in capsys.readouterr().err
