"""The colcon install has every node executable that the packages' setup.py declare, where `ros2 run`
looks for it (lib/<pkg>/<exe>), and each one starts: it reads its parameters and answers a wrong one."""
import ast
import os
import subprocess

import pytest
from rosproc import ROOT
from rosproc import executable as installed

from dr_ugv_experiments.graph import Graph

NODES = {('dr_ugv_control', 'wheel_controller'), ('dr_ugv_sim', 'diff_drive_sim'),
         ('dr_ugv_sim', 'sensor_gate'), ('dr_ugv_pursuit', 'pure_pursuit')}


def console_scripts(package: str) -> dict[str, str]:
    tree = ast.parse((ROOT / 'src' / package / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict) and any(isinstance(k, ast.Constant) and k.value == 'console_scripts'
                                              for k in node.keys):
            scripts = ast.literal_eval(node.values[0])
            return dict(s.replace(' ', '').split('=') for s in scripts)
    return {}


def test_setup_py_declares_the_node_executables():
    declared = {(pkg, exe) for pkg in {p for p, _ in NODES} for exe in console_scripts(pkg)}
    assert NODES <= declared
    entry = console_scripts('dr_ugv_control')['wheel_controller']
    assert entry == 'dr_ugv_control.nodes.wheel_controller:main'


@pytest.mark.parametrize('package,executable', sorted(NODES))
def test_installed_executable_starts(package, executable, tmp_path):
    exe = installed(package, executable)
    assert exe.is_file() and os.access(exe, os.X_OK), f'{exe}: run ./scripts/setup.sh (colcon build)'
    proc = subprocess.run([str(exe), '--ros-args', '-p', 'period:=-1.0'], cwd=tmp_path, env=Graph([]).env(),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "parameter 'period'" in proc.stderr, proc.stderr
