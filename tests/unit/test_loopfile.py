import math

import pytest

from dr_ugv_control.loopfile import PID, LoopFileError, load_loop, parse_loop

from conftest import UGV


def with_(**changes):
    data = {**UGV, **changes}
    return {k: v for k, v in data.items() if v is not None}


def test_valid_file_round_trip(tmp_path):
    path = tmp_path / 'loop.yaml'
    path.write_text('T: 0.1\nN: 3\nplant: {num: [0.1276], den: [0.1235, 1]}\n'
                    'model: {num: [0.2], den: [0.2, 1]}\ncontroller: {kind: pid, Kp: 6, Ti: 0.12}\n')
    spec = load_loop(path)
    assert spec.N == 3 and spec.T == 0.1 and spec.controller == PID(6, 0.12, 0.0)
    assert spec.model.poles()[0] == pytest.approx(-5.0)
    assert spec.mbdr_variant == 'model-matching' and spec.mbdr_resample == 'log'


def test_model_defaults_to_the_plant():
    spec = parse_loop(UGV)
    assert spec.model is spec.plant


def test_pid_without_ti_has_no_integral_action():
    spec = parse_loop(with_(controller={'kind': 'pid', 'Kp': 2}))
    assert math.isinf(spec.controller.Ti)


@pytest.mark.parametrize('data, key', [
    (with_(N=None), 'N: missing'),
    (with_(plant=None), 'plant: missing'),
    (with_(N=0), r'N: must be an integer in \[1, 1000\]'),
    (with_(N=10000), r'N: must be an integer in \[1, 1000\]'),
    (with_(T=1e-300), r'T: the fast period must be in \[0.0001, 10\] s'),
    (with_(T=1e300), r'T: the fast period must be in \[0.0001, 10\] s'),
    (with_(controller={'kind': 'pid', 'Kp': 1e308, 'Ti': 0.12}), r'controller.Kp: must be 0 or of a'),
    (with_(controller={'kind': 'pid', 'Kp': 3e-174, 'Ti': 0.12}), r'controller.Kp: must be 0 or of a'),
    (with_(model={'num': [5.6e-257], 'den': [0.2, 1]}), r'model.num: a coefficient over the leading'),
    (with_(controller={'kind': 'pid', 'Kp': 6, 'Ti': 0.12, 'Td': 1e3}), 'controller.Td: must be in'),
    (with_(controller={'kind': 'pid', 'Kp': 6, 'Ti': 0.12, 'Nd': 0}), 'controller.Nd: must be > 0'),
    (with_(plant={'num': [0.1276], 'den': [1e-300, 1]}), 'plant.num: a coefficient over the leading'),
    (with_(plant={'num': [1e-300], 'den': [1e-300, 1]}), 'plant.den: a coefficient over the leading'),
    (with_(N=2.5), 'N: must be an integer'),
    (with_(T=0), 'T: the fast period must be in'),
    (with_(T=-0.1), 'T: the fast period must be in'),
    (with_(T='0.1'), 'T: must be a number'),
    (with_(plant={'num': [1, 2, 3], 'den': [1, 1]}), 'plant: improper'),
    (with_(plant={'num': [1, 2], 'den': [1, 1]}), 'plant: must be strictly proper'),
    (with_(plant={'num': ['__import__("os")'], 'den': [1, 1]}), r'plant.num\[0\]: must be a number'),
    (with_(plant={'num': [1], 'den': [0, 1]}), 'plant.den: the leading coefficient'),
    (with_(plant={'num': [1], 'den': [1, float('nan')]}), r'plant.den\[1\]: must be a finite'),
    (with_(plant={'num': [1], 'den': []}), 'plant.den: must be a non-empty list'),
    (with_(plant={'num': [1]}), 'plant.den: missing'),
    (with_(plant={'num': [1], 'den': [1, -0.5], 'dt': 0.2}), 'plant.dt: a discrete transfer function'),
    (with_(controller={'kind': 'pi', 'Kp': 1}), 'controller.kind'),
    (with_(controller={'kind': 'pid'}), 'controller.Kp: missing'),
    (with_(controller={'kind': 'pid', 'Kp': 1, 'Ti': 0}), 'controller.Ti'),
    (with_(controller={'num': [1], 'den': [1, -1]}), 'controller.dt: missing'),
    (with_(mbdr={'variant': 'fastest'}), 'mbdr.variant'),
    (with_(plnt={'num': [1], 'den': [1, 1]}), 'plnt: unknown key'),
])
def test_malformed_loops_are_refused_with_one_line_naming_the_key(data, key):
    with pytest.raises(LoopFileError, match=key) as info:
        parse_loop(data, 'f.yaml')
    assert '\n' not in str(info.value) and str(info.value).startswith('f.yaml: ')


def test_unreadable_and_non_yaml_files(tmp_path):
    with pytest.raises(LoopFileError, match='cannot read'):
        load_loop(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('T: [0.1\n')
    with pytest.raises(LoopFileError, match='not valid YAML'):
        load_loop(bad)
    bad.write_text('- 1\n- 2\n')
    with pytest.raises(LoopFileError, match='mapping'):
        load_loop(bad)


def test_yaml_1_2_floats_and_unreadable_files(tmp_path):
    f = tmp_path / 'loop.yaml'
    f.write_text('T: 1e-1\nN: 3\nplant: {num: [1.276e-1], den: [1.235e-1, 1]}\n'
                 'controller: {kind: pid, Kp: 6, Ti: 1.2e-1}\n')
    spec = load_loop(f)
    assert spec.T == 0.1 and spec.controller.Ti == 0.12
    f.write_bytes(b'T: 0.1\n\xff\xfe\x00\x81')
    with pytest.raises(LoopFileError, match='not UTF-8 text') as err:
        load_loop(f)
    assert err.value.source == str(f) and '\n' not in str(err.value)
