"""The study's cache cannot go stale or be fooled (issues 24 and 27): a point's key hashes everything its
figures depend on and nothing else, and an entry that is not exactly what was written is computed again,
with one warning line. Counted by run_study's on_row (called for each row computed, not for a cached one).
"""
import json

import pytest
import yaml

from dr_ugv_experiments import fingerprint
from dr_ugv_experiments.study import engine
from dr_ugv_experiments.study.spec import parse_study

from conftest import small_h

TINY = {'name': 'tiny', 'scenario': 'small.yaml', 'sampling': 'random', 'samples': 2, 'seed': 3,
        'strategies': ['ic', 'mbdr'], 'reference': 'fast',
        'axes': {'gain_ratio': [0.5, 2.0], 'tau_ratio': [0.5, 2.0], 'N': [1, 3], 'loss': [0.0, 0.4],
                 'disturbance': [0.0, 1.0], 'saturation': [True]}}


@pytest.fixture
def setup(tmp_path):
    small_h(tmp_path, duration_limit=10.0, name='small')
    data = json.loads(json.dumps(TINY))
    def run() -> tuple[list[dict], int]:
        computed = set()
        study = parse_study(data, str(tmp_path / 'tiny.yaml'), base=tmp_path)
        rows = engine.run_study(study, tmp_path / 'out', jobs=1, on_row=lambda row: computed.add(row['key']))
        return rows, len(computed)
    return tmp_path, run


def test_a_damaged_or_edited_entry_is_computed_again_with_one_line(setup, capsys):
    tmp_path, run = setup
    rows, n = run()
    assert n == len({r['key'] for r in rows}) > 0
    cache = tmp_path / 'out' / 'cache'
    keys = sorted({r['key'] for r in rows})
    edited = json.loads((cache / f'{keys[0]}.json').read_text())
    edited['figures']['xte_rms_m'] = 123.0                      # an edit that keeps the JSON valid
    (cache / f'{keys[0]}.json').write_text(json.dumps(edited))
    (cache / f'{keys[1]}.json').write_text('{not json')
    (cache / f'{keys[2]}.json').write_text('')
    (cache / f'{keys[3]}.json').write_text(json.dumps([1, 2, 3]))
    capsys.readouterr()
    again, n = run()
    err = capsys.readouterr().err
    assert n == 4
    assert json.dumps(again, sort_keys=True) == json.dumps(rows, sort_keys=True)      # not 123 m
    assert 'checksum does not match its contents (damaged or edited); computed again' in err
    assert err.count('; computed again') == 4


def test_a_key_changes_with_exactly_what_the_figures_depend_on(setup):
    tmp_path, run = setup
    rows, first = run()
    assert run()[1] == 0                                         # nothing changed: all from the cache
    scenario = yaml.safe_load((tmp_path / 'small.yaml').read_text())
    scenario['compare'] = {'strategies': ['fast'], 'N': [1], 'cases': {'a': {}}}    # read by no point
    (tmp_path / 'small.yaml').write_text(yaml.safe_dump(scenario))
    assert run()[1] == 0
    h = yaml.safe_load((tmp_path / 'h.yaml').read_text())       # the path file's contents
    h['h_path']['width'] = 0.25
    (tmp_path / 'h.yaml').write_text(yaml.safe_dump(h))
    assert run()[1] == first
    real = fingerprint.code_hash()
    with pytest.MonkeyPatch.context() as mp:                   # the code that computes them
        mp.setattr(fingerprint, 'code_hash', lambda: real + 'changed')
        assert run()[1] == first


def test_the_same_study_on_a_running_dask_cluster_gives_the_same_rows(setup, tmp_path):
    """run_study with ``scheduler``: the address of a cluster started elsewhere (here a LocalCluster of this
    test, as `dask scheduler` + `dask worker` would give); its rows equal the local cluster's, bit for bit."""
    from distributed import LocalCluster
    _, run = setup
    local, _ = run()
    study = parse_study(TINY, str(tmp_path / 'tiny.yaml'), base=tmp_path)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = engine.run_study(study, tmp_path / 'remote', scheduler=cluster.scheduler_address)
    assert json.dumps(remote, sort_keys=True) == json.dumps(local, sort_keys=True)
