"""The dr-ugv node graph, one definition for `dr-ugv scenario run` (graph.py) and the launch file.

Each node: its name, package, executable and parameter file, installed under share/dr_ugv_bringup/config
(``common.yaml`` first, for every node). No ROS import: the launch file reads it too.
"""
from __future__ import annotations

__all__ = ['CONFIG', 'NODES', 'NODE_TABLE', 'params_files', 'DEFAULT_PATH', 'LOCKSTEP_PROFILE',
           'DEFAULT_SCENARIO']

CONFIG = 'package://dr_ugv_bringup/config/'
# (node name, package, executable, parameter file), in start order: the simulator first.
NODE_TABLE = (
    ('diff_drive_sim', 'dr_ugv_sim', 'diff_drive_sim', 'diff_drive_sim.yaml'),
    ('sensor_gate', 'dr_ugv_sim', 'sensor_gate', 'sensor_gate.yaml'),
    ('pure_pursuit', 'dr_ugv_pursuit', 'pure_pursuit', 'pure_pursuit.yaml'),
    ('left_wheel_controller', 'dr_ugv_control', 'wheel_controller', 'wheel_controller.yaml'),
    ('right_wheel_controller', 'dr_ugv_control', 'wheel_controller', 'wheel_controller.yaml'),
)
NODES = tuple(name for name, *_ in NODE_TABLE)
DEFAULT_PATH = 'package://dr_ugv_pursuit/paths/h_path.yaml'
DEFAULT_SCENARIO = 'package://dr_ugv_bringup/scenarios/h_path.yaml'
# Fast DDS profile of lockstep graphs: writers do not wait for positive ACKs (see the file)
LOCKSTEP_PROFILE = 'package://dr_ugv_bringup/dds/fastdds_lockstep.xml'


def params_files(name: str) -> list[str]:
    """The parameter files of node ``name``: common.yaml, then its own."""
    own = next(f for n, _, _, f in NODE_TABLE if n == name)
    return [CONFIG + 'common.yaml', CONFIG + own]
