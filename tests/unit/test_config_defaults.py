"""One fact, one place: every value an installed config file gives a parameter that a core dataclass
declares equals that dataclass's default, and every such parameter is in the file (so that neither
drifts from the other). The plant of the wheel controller's file and of the loop files is the servo's."""
import dataclasses

import pytest
import yaml

from dr_ugv_base.share import resolve
from dr_ugv_control.cmd_vel import CmdVelParams
from dr_ugv_control.ugv import EQ12
from dr_ugv_pursuit.pursuit import PursuitParams
from dr_ugv_ros.params import param_name
from dr_ugv_sim.diff_drive import OutputDisturbance
from dr_ugv_sim.gate import GateParams
from dr_ugv_sim.kinematics import DiffDriveGeometry
from dr_ugv_sim.servo import ServoParams

GEOMETRY = {'wheel_radius', 'wheel_separation'}      # in common.yaml, for every node


def parameters(config: str) -> dict:
    """The file's ``/**`` parameters, flattened to dotted names as rcl reads them."""
    data = yaml.safe_load(resolve(f'package://dr_ugv_bringup/config/{config}').read_text())
    flat = {}

    def walk(node, prefix=''):
        for key, value in node.items():
            if isinstance(value, dict):
                walk(value, f'{prefix}{key}.')
            else:
                flat[prefix + key] = value
    walk(data['/**']['ros__parameters'])
    return flat


def defaults(cls, prefix: str = '', skip: set = frozenset()) -> dict:
    return {prefix + param_name(f): f.default for f in dataclasses.fields(cls) if f.name not in skip}


@pytest.mark.parametrize('config, cls, prefix, skip', [
    ('pure_pursuit.yaml', PursuitParams, '', GEOMETRY),
    ('cmd_vel_bridge.yaml', CmdVelParams, '', set()),
    ('sensor_gate.yaml', GateParams, '', {'period', 'N'}),
    ('diff_drive_sim.yaml', OutputDisturbance, 'disturbance.', {'acts_on'}),
    ('diff_drive_sim.yaml', ServoParams, 'left.', {'back_emf'}),
    ('diff_drive_sim.yaml', ServoParams, 'right.', {'back_emf'}),
    ('common.yaml', DiffDriveGeometry, '', set()),
])
def test_an_installed_config_file_gives_each_setting_its_dataclass_default(config, cls, prefix, skip):
    given, expected = parameters(config), defaults(cls, prefix, skip)
    assert {name: given.get(name) for name in expected} == expected


def test_the_wheel_controller_and_the_loop_files_design_for_the_servo_of_eq_12():
    servo = ServoParams()
    eq12 = {'num': [servo.gain], 'den': [servo.tau, 1.0]}
    assert eq12 == EQ12     # the wheel controller's default plant and model
    given = yaml.safe_load(resolve('package://dr_ugv_bringup/config/wheel_controller.yaml').read_text())
    assert given['/**']['ros__parameters']['plant'] == eq12
    for name in ('ugv.yaml', 'ugv_mismatch.yaml'):
        loop = yaml.safe_load(resolve(f'package://dr_ugv_control/loops/{name}').read_text())
        assert loop['plant'] == eq12
