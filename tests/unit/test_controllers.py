"""Controllers files: what the synthesis designs reads back bit for bit and runs the same loop; bad files
are one error naming the file and the key."""
import numpy as np
import pytest

from dr_ugv_control.controllers import ControllersFileError, load_controllers, save_controllers
from dr_ugv_control.loopfile import parse_loop
from dr_ugv_control.strategies import make_strategy
from dr_ugv_control.synthesis import design

LOOP = parse_loop({'T': 0.1, 'N': 3, 'plant': {'num': [0.1276], 'den': [0.1235, 1]},
                   'model': {'num': [0.2], 'den': [0.2, 1]},
                   'controller': {'kind': 'pid', 'Kp': 6, 'Ti': 0.12, 'Td': 0}})


def test_a_controllers_file_reads_back_bit_for_bit_and_runs_the_same_loop(tmp_path):
    controllers = design(LOOP).controllers
    save_controllers(controllers, tmp_path / 'c.yaml')
    loaded = load_controllers(tmp_path / 'c.yaml')
    assert loaded == controllers
    e = np.random.default_rng(3).normal(size=90)
    for name in ('fast', 'ic', 'mbdr'):
        a, b = make_strategy(name, controllers), make_strategy(name, loaded)
        assert [a.update(1.0, x if k % 3 == 0 else None) for k, x in enumerate(e)] == \
            [b.update(1.0, x if k % 3 == 0 else None) for k, x in enumerate(e)]


def test_the_file_holds_the_python_control_designs_monic_coefficients(tmp_path):
    # (eqs. 13-15 themselves are checked against the paper in test_synthesis)
    des = design(LOOP)
    save_controllers(des.controllers, tmp_path / 'c.yaml')
    loaded = load_controllers(tmp_path / 'c.yaml')
    for key in ('GR', 'G1', 'G2', 'model_T'):
        tf = getattr(des, key)
        np.testing.assert_array_equal(getattr(loaded, key).num, np.squeeze(tf.num[0][0]) / tf.den[0][0][0])
        np.testing.assert_array_equal(getattr(loaded, key).den, np.squeeze(tf.den[0][0]) / tf.den[0][0][0])
    assert loaded.G1.dt == pytest.approx(0.3) and loaded.GR.dt == 0.1


@pytest.mark.parametrize('text, message', [
    ('[1, 2]', 'not a controllers file'),
    ('T: 0.1\nN: 3\nvariant: model-matching\n', 'GR: missing'),
    ('T: -1\nN: 3\nvariant: x\nGR: {}\nmodel_T: {}\nG1: {}\nG2: {}\n', 'T: a period > 0'),
    ('T: 0.1\nN: 0\nvariant: x\nGR: {}\nmodel_T: {}\nG1: {}\nG2: {}\n', 'N: an integer >= 1'),
    ('T: 0.1\nN: 3\nvariant: x\nGR: {}\nmodel_T: {}\nG1: {}\nG2: {}\n', 'variant: one of'),
    ('T: 0.1\nN: 3\nvariant: ripple-free\nGR: {num: [1, 2, 3], den: [1, 1]}\nmodel_T: {}\nG1: {}\nG2: {}\n',
     'GR: num and den'),
    ('T: 0.1\nN: 3\nvariant: ripple-free\nGR: {num: [a], den: [1, 1]}\nmodel_T: {}\nG1: {}\nG2: {}\n',
     'GR: num and den'),
])
def test_a_bad_controllers_file_is_one_error_naming_the_key(tmp_path, text, message):
    path = tmp_path / 'c.yaml'
    path.write_text(text)
    with pytest.raises(ControllersFileError, match=message) as err:
        load_controllers(path)
    assert str(err.value).startswith(f'{path}: ') and '\n' not in str(err.value)


def test_a_missing_or_binary_file_says_it_cannot_be_read(tmp_path):
    with pytest.raises(ControllersFileError, match='cannot read controllers file: No such file'):
        load_controllers(tmp_path / 'none.yaml')
    (tmp_path / 'b.yaml').write_bytes(b'\xff\xfe\x00')
    with pytest.raises(ControllersFileError, match='not UTF-8 text'):
        load_controllers(tmp_path / 'b.yaml')
