"""Shared fixtures: the paper's loops as loop-file dictionaries; the ``dds`` marker on every test under
tests/dds/, each with a DDS domain of its own. No rclpy here: ``pytest -m "not dds"`` never imports it."""
import math
from pathlib import Path

import numpy as np
import pytest

from dr_ugv_control.loopfile import parse_loop

ROOT = Path(__file__).resolve().parents[1]      # the repository
DDS_TESTS = Path(__file__).resolve().parent / 'dds'

EX1_MODEL = {'num': [1.5], 'den': [1, 2, 0.75]}                      # 1.5/((s+0.5)(s+1.5))
EX1_REAL = {'num': np.polymul([1.5], [10, 1]).tolist(),             # x (10s+1)/(100s+1)
            'den': np.polymul([1, 2, 0.75], [100, 1]).tolist()}
EX2_MODEL = {'num': [0.15], 'den': [1, -0.9], 'dt': 1}


def ex2_real(gain: float, pole: float) -> dict:
    """gain / (z^3 (z - pole)) at T = 1."""
    return {'num': [gain], 'den': [1, -pole, 0, 0, 0], 'dt': 1}


# Paper sec. 7: eq. 12 servo, PI Kp = 6, Ti = 0.12 (eq. 13 at T = 0.1 s), N = 3.
UGV = {'T': 0.1, 'N': 3, 'plant': {'num': [0.1276], 'den': [0.1235, 1]},
       'controller': {'kind': 'pid', 'Kp': 6, 'Ti': 0.12, 'Td': 0}}


@pytest.fixture
def ugv():
    return parse_loop(UGV)


@pytest.fixture
def ex1():
    return {'T': 0.1, 'N': 3, 'plant': EX1_MODEL,
            'controller': {'kind': 'pid', 'Kp': 8, 'Ti': 3.2, 'Td': 0.2, 'Nd': math.inf}}


@pytest.fixture
def ex2():
    return {'T': 1, 'N': 4, 'plant': EX2_MODEL, 'controller': {'num': [3.5, -3], 'den': [1, -1], 'dt': 1}}


def pytest_collection_modifyitems(items):
    for item in items:
        if DDS_TESTS in item.path.parents:
            item.add_marker(pytest.mark.dds)


@pytest.fixture(autouse=True)
def own_dds_domain(request, monkeypatch):
    """Each DDS test claims a domain for its duration (dr_ugv_experiments.domains), as every run does: no
    other test, run or suite of this user is on it meanwhile, and it is the one claimed longest ago
    (participants of a graph that just stopped linger in discovery). Its graphs and probes find it in
    $DR_UGV_DOMAIN_ID (monkeypatch restores it after the test); a run_scenario inside claims one more of
    its own."""
    if request.node.get_closest_marker('dds'):
        from dr_ugv_experiments.domains import claim_domain
        claim = claim_domain()
        monkeypatch.setenv('DR_UGV_DOMAIN_ID', str(claim.id))
        request.addfinalizer(claim.release)


def small_h(folder: Path, **defaults):
    """A factory of scenarios: the default scenario on a small H (0.3 m legs, in ``folder``), without its
    compare grid, with ``defaults`` and then each call's changes (keys of the scenario file). The defaults'
    scenario is written to ``folder/small.yaml`` too."""
    import yaml

    from dr_ugv_experiments.scenario import parse_scenario
    small = {'frame_id': 'odom', 'h_path': {'width': 0.3, 'height': 0.3}}
    (folder / 'h.yaml').write_text(yaml.safe_dump(small))
    data = yaml.safe_load((ROOT / 'src' / 'dr_ugv_bringup' / 'scenarios' / 'h_path.yaml').read_text())
    data.pop('compare')
    data.update(path='h.yaml', **defaults)
    (folder / 'small.yaml').write_text(yaml.safe_dump(data))
    return lambda **changes: parse_scenario({**data, **changes}, str(folder / 'small.yaml'), base=folder)
