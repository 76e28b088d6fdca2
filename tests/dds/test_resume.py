"""`scenario compare` into an --out that holds earlier results runs again only the runs whose bag is missing,
refused, or made from another scenario (path file contents included) or another code; --fresh runs all.
Counted at the runner's boundary (runner._run); the runs are real."""
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from dr_ugv_experiments import fingerprint, runner
from dr_ugv_experiments.cli import main

from conftest import small_h

DR_UGV = Path(sys.executable).with_name('dr-ugv')


@pytest.fixture
def grid(tmp_path):
    small_h(tmp_path, name='small_h', duration_limit=6.0)
    data = yaml.safe_load((tmp_path / 'small.yaml').read_text())
    data['compare'] = {'strategies': ['ic'], 'N': [3], 'cases': {'a': {}, 'b': {'seed': 1}}}
    (tmp_path / 'grid.yaml').write_text(yaml.safe_dump(data))
    return tmp_path / 'grid.yaml'


def test_a_compare_runs_again_exactly_what_is_missing_refused_or_made_from_other_inputs(grid, tmp_path,
                                                                                    monkeypatch):
    real, ran = runner._run, []

    def counted(scn, bag, *args):
        ran.append(bag.name)
        return real(scn, bag, *args)
    monkeypatch.setattr(runner, '_run', counted)
    out = tmp_path / 'out'

    def compare(*extra) -> list[str]:
        ran.clear()
        assert main(['scenario', 'compare', str(grid), '--out', str(out), '--jobs', '1', *extra]) == 0
        return sorted(ran)
    assert compare() == ['a_ic_N3', 'b_ic_N3']
    report = (out / 'report.json').read_text()
    assert compare() == []                                          # all kept
    assert (out / 'report.json').read_text() == report              # and reported alike
    (out / 'b_ic_N3' / 'metadata.yaml').unlink()                    # refused: run again, the old set aside
    assert compare() == ['b_ic_N3']
    assert (out / 'b_ic_N3.previous').is_dir()
    assert compare('--fresh') == ['a_ic_N3', 'b_ic_N3']
    h = yaml.safe_load((tmp_path / 'h.yaml').read_text())          # the path file's contents change
    h['h_path']['width'] = 0.25
    (tmp_path / 'h.yaml').write_text(yaml.safe_dump(h))
    assert compare() == ['a_ic_N3', 'b_ic_N3']
    data = yaml.safe_load(grid.read_text())                         # the unused part of the grid: no run
    data['compare']['cases']['c'] = {'seed': 2}
    grid.write_text(yaml.safe_dump(data))
    assert compare() == ['c_ic_N3']
    monkeypatch.setattr(fingerprint, 'code_hash', lambda: 'another version of the code')
    assert compare() == ['a_ic_N3', 'b_ic_N3', 'c_ic_N3']


@pytest.mark.parametrize('jobs', ['1', '2'])
def test_ctrl_c_ends_a_compare_with_one_line_and_keeps_every_finished_run(grid, tmp_path, jobs):
    """SIGINT to the compare's whole process group, as a terminal's Ctrl-C sends it, once a run is done:
    exit 130, one line, no traceback; the same command then runs only what is missing."""
    out = tmp_path / 'out'
    cmd = [str(DR_UGV), 'scenario', 'compare', str(grid), '--out', str(out), '--jobs', jobs]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if re.match(r'\[\d/2\] \w+: [\d.]+ s simulated', line):
            break
    os.killpg(proc.pid, signal.SIGINT)
    _, rest = proc.communicate(timeout=120)
    err = ''.join(lines) + rest
    assert proc.returncode == 130, err
    assert 'Traceback' not in err
    assert err.strip().splitlines()[-1].startswith('dr-ugv scenario compare: interrupted; every finished run')
    finished = re.match(r'\[\d/2\] (\w+):', lines[-1]).group(1)
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f'{finished}: kept' in again.stderr


def test_ctrl_c_ends_a_study_with_one_line_and_keeps_what_it_computed(tmp_path):
    """SIGINT to the study's whole process group, as a terminal's Ctrl-C, once some points are cached: exit
    130, one line, no traceback (Dask's messages are in dask.log); the same command then completes it."""
    small = tmp_path / 'small'
    small.mkdir()
    small_h(small, duration_limit=30.0, name='small')
    spec = {'name': 'tiny', 'scenario': str(small / 'small.yaml'), 'sampling': 'random', 'samples': 60,
            'seed': 3, 'strategies': ['ic', 'mbdr'], 'reference': 'fast',
            'axes': {'gain_ratio': [0.5, 2.0], 'tau_ratio': [0.5, 2.0], 'N': [1, 3, 5], 'loss': [0.0, 0.4],
                     'disturbance': [0.0, 1.0], 'saturation': [True, False]}}
    (tmp_path / 'tiny.yaml').write_text(yaml.safe_dump(spec))
    cmd = [str(DR_UGV), 'study', str(tmp_path / 'tiny.yaml'), '--out',
           str(tmp_path / 'out'), '--jobs', '2']
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    cache = tmp_path / 'out' / 'cache'
    deadline = time.monotonic() + 120
    while not (cache.is_dir() and any(cache.glob('*.json'))) and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip('the study finished before the interrupt arrived')
    assert proc.returncode == 130, err
    assert 'Traceback' not in err
    assert err.strip().splitlines()[-1].startswith('dr-ugv study: interrupted; every point computed is')
    kept = len(list(cache.glob('*.json')))
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert kept <= len(list(cache.glob('*.json')))
    # its stderr is no terminal: a progress line as each chunk of points ends, the last one at 100 %
    progress = [ln for ln in again.stderr.splitlines() if re.match(r'tiny: \d+/\d+ points \(\d+ %\)', ln)]
    assert progress and '(100 %)' in progress[-1]
