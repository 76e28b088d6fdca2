"""The launch file for a full ROS 2 install (launch is not installable here): static checks only.

It must start exactly the node graph that `dr-ugv scenario run` starts: both read one table
(dr_ugv_bringup.stack), with installed parameter files; every argument has a default; and colcon installs
it where `ros2 launch dr_ugv_bringup h_path.launch.py` looks for it.
"""
import ast
import re

from dr_ugv_base.share import resolve, share
from dr_ugv_bringup.stack import FRONT_ENDS, NODE_TABLE, NODES, stack

from conftest import ROOT

LAUNCH = ROOT / 'src' / 'dr_ugv_bringup' / 'launch' / 'h_path.launch.py'


def entry_points(package):
    text = (ROOT / 'src' / package / 'setup.py').read_text()
    return set(re.findall(r"'([\w-]+) = [\w.]+:main'", text))


def test_the_launch_file_and_the_scenario_runner_start_one_graph():
    tree = ast.parse(LAUNCH.read_text())
    imported = {a.name for n in tree.body if isinstance(n, ast.ImportFrom)
                and n.module == 'dr_ugv_bringup.stack' for a in n.names}
    assert 'NODE_TABLE' in imported                       # the launch file's node list is the stack's
    loops = [n for n in ast.walk(tree)
             if isinstance(n, ast.For) and getattr(n.iter, 'id', '') == 'NODE_TABLE']
    assert loops, 'the launch file starts a node for each entry of NODE_TABLE'
    specs = stack() + stack(nodes=('diff_drive_sim', 'sensor_gate', *NODES[3:], *FRONT_ENDS))[-1:]
    assert [s.name for s in specs] == list(NODES) + list(FRONT_ENDS) == [n for n, *_ in NODE_TABLE]
    for spec, (name, package, executable, params) in zip(specs, NODE_TABLE, strict=True):
        assert executable in entry_points(package), (package, executable)
        assert (spec.name, spec.package, spec.executable) == (name, package, executable)
        assert spec.params_files[-1].endswith(f'/config/{params}')
        assert all(resolve(f).is_file() for f in spec.params_files)       # installed


def test_every_launch_argument_has_a_default():
    tree = ast.parse(LAUNCH.read_text())
    declared = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, 'id', '') ==
                'DeclareLaunchArgument']
    assert len(declared) >= 6
    assert all(any(k.arg == 'default_value' for k in n.keywords) for n in declared)


def test_colcon_installs_the_launch_file_and_the_data():
    installed = share('dr_ugv_bringup') / 'launch' / LAUNCH.name
    assert installed.read_text() == LAUNCH.read_text()
    data = [('dr_ugv_bringup', 'config'), ('dr_ugv_bringup', 'scenarios'), ('dr_ugv_bringup', 'dds'),
            ('dr_ugv_bringup', 'studies'),
            ('dr_ugv_pursuit', 'paths'), ('dr_ugv_control', 'loops')]
    for package, folder in data:
        source = sorted(p.name for p in (ROOT / 'src' / package / folder).iterdir())
        assert sorted(p.name for p in (share(package) / folder).iterdir()) == source, (package, folder)


def test_the_launch_file_hands_the_managed_nodes_to_nav2_lifecycle_manager_with_its_own_parameter_names():
    """nav2_lifecycle_manager (navigation2 jazzy, lifecycle_manager.cpp) declares node_names, autostart and
    bond_timeout (0 disables the bond, which these nodes do not hold); its executable is lifecycle_manager."""
    tree = ast.parse(LAUNCH.read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, 'id', '') == 'Node'
             and any(k.arg == 'package' and getattr(k.value, 'value', '') == 'nav2_lifecycle_manager'
                     for k in n.keywords)]
    assert len(calls) == 1
    kw = {k.arg: k.value for k in calls[0].keywords}
    assert kw['executable'].value == 'lifecycle_manager'
    params = kw['parameters'].elts[0]
    keys = {k.value: v for k, v in zip(params.keys, params.values, strict=True)}
    assert set(keys) >= {'node_names', 'autostart', 'bond_timeout'}
    assert keys['bond_timeout'].value == 0.0 and keys['autostart'].value is True
