"""How well the robot graph keeps wall-clock pace: the gate's lateness after each t_k and its late and missed
periods, quiet and with both cores busy (two `python -c 'while True: pass'` beside it).

The graph of a robot (dr_ugv_bringup.stack(robot=True): the gate on the node clock, both wheel controllers,
cmd_vel_bridge) runs on the tests' stand-in robot (tests/dds/standin_robot.py: ros2_control's topic shapes,
the eq. 12 servos at 100 Hz), driven by a constant velocity command, for ``--duration`` s each way. Figures
from the gate's /diagnostics windows (1 s each): the median of their p50 lateness, the largest p99 and max,
and the late and missed periods in all.

Run: .venv/bin/python benchmarks/bench_wallclock.py [--duration 30]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / 'tests' / 'dds')]


def run(duration: float) -> dict[str, float]:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistStamped
    from neighbours import ForeignNode
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from standin_robot import StandInRobot

    from dr_ugv_bringup.stack import stack
    from dr_ugv_experiments.graph import Graph
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    nodes = ('sensor_gate', 'left_wheel_controller', 'right_wheel_controller', 'cmd_vel_bridge')
    with ForeignNode('bench') as bench, Graph(stack('mbdr', nodes=nodes, probe=None, robot=True),
                                              use_sim_time=False, lockstep=False) as graph, \
            StandInRobot(bench.node):
        bench.listen('/diagnostics', DiagnosticArray, qos)
        cmd = bench.node.create_publisher(TwistStamped, '/cmd_vel', qos)
        graph.start()
        end = time.monotonic() + duration
        while time.monotonic() < end:
            graph.check_alive()
            msg = TwistStamped()
            msg.header.stamp = bench.node.get_clock().now().to_msg()
            msg.twist.linear.x = 0.035
            cmd.publish(msg)
            time.sleep(0.05)
        graph.stop()
        windows = [{kv.key: kv.value for kv in s.values} for d in bench.get('/diagnostics') for s in d.status
                   if s.name.endswith('sensor_gate')]
    timed = [w for w in windows if 'lateness_p50_ms' in w]
    last = windows[-1]
    return {'windows': len(timed), 'p50_ms': statistics.median(float(w['lateness_p50_ms']) for w in timed),
            'p99_ms': max(float(w['lateness_p99_ms']) for w in timed),
            'max_ms': max(float(w['lateness_max_ms']) for w in timed), 'periods': int(last['periods']),
            'late': int(last['late']), 'missed': int(last['missed_deadlines'])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=30.0, help='s of each run')
    args = ap.parse_args()
    quiet = run(args.duration)
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(2)]
    try:
        loaded = run(args.duration)
    finally:
        for p in busy:
            p.kill()
    for name, r in (('quiet', quiet), ('two busy loops', loaded)):
        print(f"{name}: lateness after t_k p50 {r['p50_ms']:.2f} ms, p99 {r['p99_ms']:.2f} ms, max "
              f"{r['max_ms']:.2f} ms over {r['windows']} s; {r['late']} late and {r['missed']} missed of "
              f"{r['periods']} periods")


if __name__ == '__main__':
    main()
