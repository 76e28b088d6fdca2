"""`scenario compare` into an --out that holds earlier results runs again only the runs whose bag is missing,
refused, or made from another scenario (path file contents included) or another code; --fresh runs all.
Counted at the runner's boundary (runner._run); the runs are real."""
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from dr_ugv_bringup import fingerprint, runner
from dr_ugv_bringup.cli import main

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
