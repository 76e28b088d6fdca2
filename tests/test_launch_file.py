"""The launch file for a full ROS 2 install (launch is not installable here): static checks only.

It must start exactly the node graph that `dr-ugv scenario run` starts, with existing parameter files,
and be installed by colcon where `ros2 launch dr_ugv_bringup h_path.launch.py` looks for it.
"""
import ast
import re

from rosproc import INSTALL, ROOT

from dr_ugv_bringup.graph import NODES, stack

LAUNCH = ROOT / 'src' / 'dr_ugv_bringup' / 'launch' / 'h_path.launch.py'


def launch_nodes():
    tree = ast.parse(LAUNCH.read_text())
    nodes = next(n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == 'NODES')
    return ast.literal_eval(nodes.value)


def entry_points(package):
    text = (ROOT / 'src' / package / 'setup.py').read_text()
    return set(re.findall(r"'([\w-]+) = [\w.]+:main'", text))


def test_the_launch_file_starts_the_graph_of_the_scenario_runner():
    declared = launch_nodes()
    assert [name for _, _, name, _ in declared] == list(NODES)
    by_name = {spec.name: spec for spec in stack()}
    for package, executable, name, params in declared:
        assert executable in entry_points(package), (package, executable)
        assert (by_name[name].package, by_name[name].executable) == (package, executable)
        assert (ROOT / 'ros2_ws' / 'params' / params).is_file()
        assert f'ros2_ws/params/{params}' in by_name[name].params_files


def test_colcon_installs_the_launch_file():
    installed = INSTALL / 'dr_ugv_bringup' / 'share' / 'dr_ugv_bringup' / 'launch' / LAUNCH.name
    assert installed.read_text() == LAUNCH.read_text()
