"""Every installed node executable, started as a user would with `ros2 run` from an unrelated directory and
no argument, comes up on its installed defaults (parameter defaults, the installed H path, the stack's
topics for the recorder) and exits cleanly on SIGINT."""
import signal
import threading
import time

import pytest
from rosproc import ros_env, start

from dr_ugv_bag import open_bag
from dr_ugv_bag.rosio import recorded_topics
from dr_ugv_base.share import resolve
from dr_ugv_bringup.stack import DEFAULT_PATH, NODE_TABLE
from dr_ugv_pursuit.path import load_path

# The start-up line each node logs once it is built and spinning.
UP = {'diff_drive_sim': 'lockstep simulation, T = 0.1 s', 'sensor_gate': 'gate: T = 0.1 s, N = 3',
      'pure_pursuit': f'following {DEFAULT_PATH} ({load_path(resolve(DEFAULT_PATH)).length:.2f} m)',
      'wheel_controller': 'controller for', 'cmd_vel_bridge': '/cmd_vel (TwistStamped) -> /wheel_speed_ref',
      'wheel_odometry': 'odometry of', 'recorder': 'recording'}
EXECUTABLES = sorted({(pkg, exe) for _, pkg, exe, _ in NODE_TABLE} | {('dr_ugv_bag', 'recorder')})


@pytest.mark.parametrize('package,executable', EXECUTABLES)
def test_an_installed_node_comes_up_on_its_defaults_anywhere(package, executable, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                  # an unrelated working directory
    proc = start(package, executable, ros_env())
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stderr.readline, '')), daemon=True)
    reader.start()
    deadline = time.monotonic() + 30
    while not any(UP[executable] in ln for ln in lines) and proc.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.05)
    up = any(UP[executable] in ln for ln in lines)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=30)
    reader.join(timeout=5)
    assert up, ''.join(lines)
    assert proc.returncode == 0, ''.join(lines)
    if executable == 'recorder':                 # a bag named for the time, with the stack's topics
        bag, = (tmp_path / 'bags').iterdir()
        stack_topics = {t.split(':')[0] for t in recorded_topics()[0]}
        assert sorted(open_bag(bag).topics) == sorted(stack_topics) and '/tf' in stack_topics
