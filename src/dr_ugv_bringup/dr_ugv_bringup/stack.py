"""The dr-ugv node graph, one definition for `dr-ugv scenario run` (graph.py) and the launch file.

Each node: its name, package, executable and parameter file, installed under share/dr_ugv_bringup/config
(``common.yaml`` first, for every node); :func:`stack` makes the command lines of a graph of them. No ROS
import: the launch file reads it too.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from dr_ugv_base.share import executable, resolve
from dr_ugv_ros.interfaces import WHEELS, graph_qos_overrides, publishers

__all__ = ['CONFIG', 'NODES', 'FRONT_ENDS', 'NODE_TABLE', 'ROBOT_NODES', 'ROBOT_CONFIG', 'ROBOT_INPUTS',
           'params_files', 'DEFAULT_PATH', 'LOCKSTEP_PROFILE',
           'DEFAULT_SCENARIO', 'NodeSpec', 'stack', 'publisher_count']

CONFIG = 'package://dr_ugv_bringup/config/'
# (node name, package, executable, parameter file), in start order: the simulator first.
NODE_TABLE = (
    ('diff_drive_sim', 'dr_ugv_sim', 'diff_drive_sim', 'diff_drive_sim.yaml'),
    ('sensor_gate', 'dr_ugv_sim', 'sensor_gate', 'sensor_gate.yaml'),
    ('pure_pursuit', 'dr_ugv_pursuit', 'pure_pursuit', 'pure_pursuit.yaml'),
    ('left_wheel_controller', 'dr_ugv_control', 'wheel_controller', 'wheel_controller.yaml'),
    ('right_wheel_controller', 'dr_ugv_control', 'wheel_controller', 'wheel_controller.yaml'),
    ('wheel_odometry', 'dr_ugv_control', 'wheel_odometry', 'wheel_odometry.yaml'),
    ('cmd_vel_bridge', 'dr_ugv_control', 'cmd_vel_bridge', 'cmd_vel_bridge.yaml'),
)
# The scenario graph; the velocity front end is for robots driven by another planner.
FRONT_ENDS = ('cmd_vel_bridge',)
# The executables whose nodes are managed lifecycle nodes (dr_ugv_ros.lifecycle), which a lifecycle manager
# brings up in NODE_TABLE's order (the wheel controllers last) and down in the reverse one
MANAGED_EXECUTABLES = frozenset({'sensor_gate', 'pure_pursuit', 'wheel_controller', 'cmd_vel_bridge'})
NODES = tuple(name for name, *_ in NODE_TABLE if name not in FRONT_ENDS)
# On a robot: no simulator; config/robot.yaml after each node's own file; topics its drivers publish
ROBOT_NODES = tuple(name for name in NODES if name != 'diff_drive_sim')
ROBOT_CONFIG = CONFIG + 'robot.yaml'
ROBOT_INPUTS = frozenset({'/joint_states'})
DEFAULT_PATH = 'package://dr_ugv_pursuit/paths/h_path.yaml'
DEFAULT_SCENARIO = 'package://dr_ugv_bringup/scenarios/h_path.yaml'
# Fast DDS profile of lockstep graphs: writers do not wait for positive ACKs (see the file)
LOCKSTEP_PROFILE = 'package://dr_ugv_bringup/dds/fastdds_lockstep.xml'


def params_files(name: str) -> list[str]:
    """The parameter files of node ``name``: common.yaml, then its own."""
    own = next(f for n, _, _, f in NODE_TABLE if n == name)
    return [CONFIG + 'common.yaml', CONFIG + own]


@dataclass
class NodeSpec:
    """One node process: package, executable, node name, parameter files (paths, or package:// names of
    installed files), -p overrides, namespace (empty: the root)."""

    package: str
    executable: str
    name: str
    params_files: list[str] = field(default_factory=list)
    overrides: dict[str, Any] = field(default_factory=dict)
    namespace: str = ''

    def command(self, use_sim_time: bool = True, overrides_file: Path | None = None) -> list[str]:
        """The command line. The overrides go in ``overrides_file`` (written by :meth:`write_overrides`), a
        params file given after the installed ones, whose sections are all ``/**``, so the later wins."""
        cmd = [str(executable(self.package, self.executable)), '--ros-args', '-r', f'__node:={self.name}']
        if self.namespace:
            cmd += ['-r', f'__ns:={self.namespace}']
        for f in self.params_files:
            cmd += ['--params-file', str(resolve(f))]
        if overrides_file is not None:
            cmd += ['--params-file', str(overrides_file)]
        cmd += ['-p', f'use_sim_time:={"true" if use_sim_time else "false"}']
        return cmd

    def write_overrides(self, directory: str | Path) -> Path | None:
        if not self.overrides:
            return None
        path = Path(directory) / f'{self.name}.overrides.yaml'
        path.write_text(yaml.safe_dump({'/**': {'ros__parameters': dict(self.overrides)}}))
        return path


def publisher_count(topic: str, names: set[str]) -> int:
    """How many of the nodes ``names`` publish ``topic``."""
    return len(publishers(topic, names))


def stack(strategy: str = 'mbdr', N: int | None = None, overrides: dict[str, dict[str, Any]] | None = None,
          nodes: tuple[str, ...] = NODES, probe: str | None = 'probe', namespace: str = '',
          robot: bool = False) -> list[NodeSpec]:
    """The standard graph with ``strategy`` on both wheels. N defaults to 1 for ``fast`` (the paper's
    single-rate loop measures every period) and 3 otherwise; it is set on every node. ``overrides`` maps
    a node name to extra -p values; ``nodes`` selects which to start (the wheel controllers follow
    cmd_vel_bridge's references when it runs instead of the planner). The simulator waits before t_0 for
    the other nodes and for the ``probe`` node (None: no probe). Every node gets the graph's QoS overrides
    (:func:`dr_ugv_ros.interfaces.graph_qos_overrides`) and ``namespace``. ``robot``: the graph of a robot
    (no simulator): config/robot.yaml after each node's own file, and the robot's drivers' topics
    (:data:`ROBOT_INPUTS`) read with the profile a foreign publisher matches."""
    N = N if N is not None else (1 if strategy == 'fast' else 3)
    table = {name: NodeSpec(package, exe, name, params_files(name) + ([ROBOT_CONFIG] if robot else []))
             for name, package, exe, _ in NODE_TABLE}
    for wheel in WHEELS:
        table[f'{wheel}_wheel_controller'].overrides.update(wheel=wheel, strategy=strategy)
        if 'cmd_vel_bridge' in nodes and 'pure_pursuit' not in nodes:
            table[f'{wheel}_wheel_controller'].overrides['reference_mode'] = 'latest'
    wait = [n for n in nodes if n != 'diff_drive_sim'] + ([probe] if probe else [])
    if wait:
        table['diff_drive_sim'].overrides['wait_for_nodes'] = wait
    specs = []
    for name in nodes:
        spec = table[name]
        foreign = ROBOT_INPUTS if robot else frozenset()
        spec.overrides = {'N': N, **graph_qos_overrides(name, namespace, foreign), **spec.overrides,
                          **(overrides or {}).get(name, {})}
        spec.namespace = namespace
        specs.append(spec)
    return specs
