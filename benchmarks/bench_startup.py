"""Start-up costs: `dr-ugv --help`, each installed node from exec to its start-up line, a short scenario run.

Each figure is the median of ``--repeat`` trials, printed beside the cost of `python -c pass` in the venv
(its .pth bootstrapper re-executes every process once) measured in the same run. Targets (issue 11):
`dr-ugv --help` <= 0.5 s, a node ready <= 1.5 s after exec, a 20-simulated-second run <= 5 s.

Run: .venv/bin/python benchmarks/bench_startup.py [--repeat 5]
"""
from __future__ import annotations

import argparse
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from dr_ugv_base.share import executable, resolve
from dr_ugv_bringup.stack import DEFAULT_SCENARIO, NODE_TABLE
from dr_ugv_control.controllers import save_controllers
from dr_ugv_control.loopfile import load_loop
from dr_ugv_control.synthesis import design
from dr_ugv_experiments.runner import run_scenario
from dr_ugv_experiments.scenario import load_scenario

# The line each node logs once it is built (tests/test_installed_nodes.py uses the same ones).
UP = {'diff_drive_sim': 'simulation, T =', 'sensor_gate': 'gate: T =', 'pure_pursuit': 'following ',
      'wheel_controller': 'controller for', 'cmd_vel_bridge': '/cmd_vel (', 'wheel_odometry': 'odometry of',
      'recorder': 'recording'}


def wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    return time.perf_counter() - t0


def node_ready(package: str, exe: str, cwd: str, args: tuple[str, ...] = ()) -> float:
    """Seconds from exec to the node's start-up line (then SIGINT)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([str(executable(package, exe)), *args], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    ready = threading.Event()

    def watch() -> None:
        for line in proc.stderr:
            if UP[exe] in line:
                ready.set()
    threading.Thread(target=watch, daemon=True).start()
    ready.wait(60)
    took = time.perf_counter() - t0
    proc.send_signal(signal.SIGINT)
    proc.wait(30)
    return took


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=5)
    args = parser.parse_args()
    med = statistics.median
    base = med(wall([sys.executable, '-c', 'pass']) for _ in range(args.repeat))
    print(f'python -c pass (baseline): {base:.2f} s')
    imported = med(wall([sys.executable, '-c', 'import rclpy, numpy']) for _ in range(args.repeat))
    print(f'python -c "import rclpy, numpy" (the baseline of a run): {imported:.2f} s')
    dr_ugv = str(Path(sys.executable).with_name('dr-ugv'))
    helped = med(wall([dr_ugv, '--help']) for _ in range(args.repeat))
    print(f'dr-ugv --help: {helped:.2f} s ({helped / base:.1f}x the baseline; target <= 0.5 s)')
    with tempfile.TemporaryDirectory() as tmp:
        for package, exe in sorted({(p, e) for _, p, e, _ in NODE_TABLE} | {('dr_ugv_bag', 'recorder')}):
            took = med(node_ready(package, exe, tmp) for _ in range(args.repeat))
            print(f'{exe}: ready {took:.2f} s after exec ({took / base:.1f}x the baseline; target <= 1.5 s)')
        # As a scenario run starts it: given its controllers file, it needs no python-control.
        save_controllers(design(load_loop(resolve('package://dr_ugv_control/loops/ugv.yaml'))).controllers,
                         Path(tmp) / 'c.yaml')
        given = ('--ros-args', '-p', f'controllers_file:={Path(tmp) / "c.yaml"}')
        took = med(node_ready('dr_ugv_control', 'wheel_controller', tmp, given) for _ in range(args.repeat))
        print(f'wheel_controller with a controllers file: ready {took:.2f} s after exec ({took / base:.1f}x '
              'the baseline; target <= 1.5 s)')
        scn = load_scenario(DEFAULT_SCENARIO)
        for hosted, how in ((False, 'a process per node, as `scenario run --processes` does'),
                            (True, 'hosted, as `scenario run` does')):
            runs = [run_scenario(scn, Path(tmp) / f'run{hosted}{i}', duration=20.0, hosted=hosted).wall_time
                    for i in range(args.repeat)]
            print(f'a 20-simulated-second scenario run ({how}): {med(runs):.2f} s wall (min {min(runs):.2f}, '
                  f'max {max(runs):.2f}): {med(runs) / imported:.1f}x the import of rclpy and numpy '
                  '(target <= 15x)')


if __name__ == '__main__':
    main()
