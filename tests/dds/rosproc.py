"""Running the installed ROS 2 executables as separate processes in tests, isolated on DDS."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

from dr_ugv_base import share
from dr_ugv_experiments.graph import die_with_parent, domain_id

ROOT = Path(__file__).resolve().parents[2]
INSTALL = ROOT / 'ros2_ws' / 'install'      # this workspace's colcon install


def ros_env() -> dict[str, str]:
    """The test's own ROS_DOMAIN_ID (conftest) and localhost-only discovery."""
    return {**os.environ, 'ROS_DOMAIN_ID': str(domain_id()), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def executable(pkg: str, exe: str) -> Path:
    """lib/<pkg>/<exe> of the install, found through the ament index as `ros2 run` finds it."""
    return share.executable(pkg, exe)


def start(pkg: str, exe: str, env: dict[str, str], *ros_args: str) -> subprocess.Popen:
    cmd = [str(executable(pkg, exe))]
    if ros_args:
        cmd += ['--ros-args', *ros_args]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=die_with_parent)
