"""The layers: the cores import no ROS; the nodes import no python-control, scipy or matplotlib (so that they
start in a fraction of a second)."""
import json
import pkgutil
import subprocess
import sys

import pytest

from conftest import ROOT

CORE_PACKAGES = ('dr_ugv_control', 'dr_ugv_sim', 'dr_ugv_pursuit')
# The bring-up's modules that work on files and arrays only (the rest run or talk to node processes).
BRINGUP_CORE = ('bag', 'stamps', 'verify', 'analysis', 'analysis.plots', 'comparison', 'scenario', 'offline',
                'stack')
NODES = ('dr_ugv_control.nodes.wheel_controller', 'dr_ugv_control.nodes.cmd_vel_bridge',
         'dr_ugv_sim.nodes.diff_drive_sim', 'dr_ugv_sim.nodes.sensor_gate', 'dr_ugv_pursuit.nodes.planner',
         'dr_ugv_bringup.nodes.recorder')


def loaded_after_import(modules: list[str]) -> set[str]:
    """The top-level packages in sys.modules of a fresh interpreter after importing ``modules``."""
    code = (f'import importlib, json, sys\nfor m in {modules!r}: importlib.import_module(m)\n'
            'print(json.dumps(sorted({k.split(".")[0] for k in sys.modules})))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True, cwd=ROOT)
    return set(json.loads(out.stdout.splitlines()[-1]))


def core_modules() -> list[str]:
    out = [f'dr_ugv_bringup.{m}' for m in BRINGUP_CORE] + ['dr_ugv_ros.interfaces']
    for package in CORE_PACKAGES:
        path = ROOT / 'src' / package / package
        out += [f'{package}.{m.name}' for m in pkgutil.iter_modules([str(path)]) if m.name != 'nodes']
    return out


def test_the_cores_import_no_ros():
    modules = core_modules()
    assert 'dr_ugv_control.synthesis' in modules and 'dr_ugv_bringup.analysis' in modules
    assert {'rclpy', 'rosidl_runtime_py', 'rpyutils'} & loaded_after_import(modules) == set()


@pytest.mark.parametrize('node', NODES)
def test_a_node_imports_no_python_control_scipy_or_matplotlib(node):
    assert {'control', 'scipy', 'matplotlib'} & loaded_after_import([node]) == set()

