"""The stack without its simulator, on a stand-in robot with ros2_control's topic shapes (standin_robot.py:
joint_state_broadcaster's /joint_states, a forward_command_controller per wheel, a motion-capture pose),
at wall-clock pace: the gate samples the pose and the wheel speeds on the N T grid, the wheel controllers
command the forward controllers, the wheel odometry follows the joints and the pose samples."""
import math
import time

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from neighbours import ForeignNode
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import TimeReference
from standin_robot import StandInRobot

from dr_ugv_bringup.stack import stack
from dr_ugv_control.strategies import make_strategy
from dr_ugv_control.supervisor import LoopSupervisor
from dr_ugv_control.synthesis import design
from dr_ugv_experiments.graph import Graph
from dr_ugv_msgs.msg import PursuitTracking
from dr_ugv_sim.diff_drive import DiffDriveParams, DiffDriveSim

from conftest import UGV, parse_loop

REF = 1.0           # rad/s on both wheels: v = 0.035 m/s
# teleop_twist_keyboard / Nav2's velocity publisher: reliable, volatile, depth 10 (rclpy's default)
TELEOP_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def offline_response(strategy: str, N: int, periods: int) -> np.ndarray:
    """The same loop on the simulator's servo, period by period (the core alone): the wheel speed at each
    t_k for a reference REF from t = 0, a sample every N periods."""
    controllers = design(parse_loop({**UGV, 'N': N})).controllers
    loop = LoopSupervisor(make_strategy(strategy, controllers), N, 0.1)
    sim = DiffDriveSim(DiffDriveParams())
    out = []
    for k in range(periods):
        y = sim.state().left.measured_speed
        sampled = k % N == 0
        u = loop.step(k, REF, y if sampled else None, sampled)
        out.append(y)
        sim.step(u, u)
    return np.array(out)


def robot_graph(strategy: str, nodes, **overrides):
    N = 1 if strategy == 'fast' else 3
    return stack(strategy, N=N, nodes=nodes, probe=None, robot=True, overrides=overrides)


@pytest.mark.parametrize('strategy', ['fast', 'ic', 'mbdr'])
def test_the_wheel_loops_reach_on_the_robot_what_they_reach_in_the_simulator(strategy):
    """A constant velocity command (teleop's shape, through cmd_vel_bridge) for 6 s: each wheel's speed
    over the last 2 s is the simulator's steady state within 0.02 rad/s (2 %: the controller's command
    reaches the forward controller some ms into the period and is held at the robot's 100 Hz, a delay the
    integral action does not see in steady state), and it gets within 10 % of the reference no later than
    0.5 s after the loop in the simulator does (the wall clock's start-up and latency). The 6 s count from
    the gate's first sample (before it, discovery: the robot's topics are not yet matched)."""
    N = 1 if strategy == 'fast' else 3
    want = offline_response(strategy, N, 60)
    rise = 0.1 * np.argmax(np.abs(want - REF) < 0.1 * REF)
    nodes = ('sensor_gate', 'left_wheel_controller', 'right_wheel_controller', 'cmd_vel_bridge')
    with ForeignNode('teleop') as teleop, Graph(robot_graph(strategy, nodes), use_sim_time=False,
                                                lockstep=False) as graph, StandInRobot(teleop.node) as robot:
        teleop.listen('/sensor/schedule', TimeReference, TELEOP_QOS)
        cmd = teleop.node.create_publisher(TwistStamped, '/cmd_vel', TELEOP_QOS)
        graph.start()
        t0 = deadline = None
        while t0 is None or time.monotonic() - t0 < 6.0:
            graph.check_alive()
            if t0 is None and any(m.source == 'sample' for m in teleop.get('/sensor/schedule')):
                t0 = time.monotonic()           # the first sample: the loops run from here
            deadline = deadline or time.monotonic() + 30
            assert time.monotonic() < deadline, 'no sample came'
            msg = TwistStamped()
            msg.header.stamp = teleop.node.get_clock().now().to_msg()
            msg.twist.linear.x = REF * 0.035
            cmd.publish(msg)
            time.sleep(0.05)
        robot.stop()
        graph.stop()
    speeds = np.array(robot.speeds)
    t = speeds[:, 0] - t0
    for j in (1, 2):
        # from when this wheel moves: each controller starts once its own forward controller is matched
        started = t[np.argmax(np.abs(speeds[:, j]) > 0.05)]
        steady = speeds[t > t[-1] - 2.0, j].mean()
        assert steady == pytest.approx(want[-20:].mean(), abs=0.02), (strategy, j, speeds[::25, j].round(2))
        reached = t[np.argmax(np.abs(speeds[:, j] - REF) < 0.1 * REF)] - started
        assert reached <= rise + 0.5, (strategy, j, reached, rise, started)
    assert robot.refused == 0


def test_a_short_path_is_tracked_at_wall_clock_pace_with_corrected_odometry(tmp_path):
    """A 0.12 m straight path ahead of the robot: the planner reaches its goal from the gate's samples of
    the motion capture, and the wheel odometry, corrected by each sample, stays within 5 mm of the robot."""
    path = tmp_path / 'line.yaml'
    path.write_text(yaml.safe_dump({'frame_id': 'odom', 'points': [[0.0, 0.0], [0.0, 0.12]]}))
    nodes = ('sensor_gate', 'pure_pursuit', 'left_wheel_controller', 'right_wheel_controller',
             'wheel_odometry')
    with ForeignNode('viewer') as viewer, Graph(robot_graph('mbdr', nodes, pure_pursuit={
            'path_file': str(path)}, wheel_odometry={'initial_pose.yaw': math.pi / 2}),
            use_sim_time=False, lockstep=False) as graph, StandInRobot(viewer.node) as robot:
        viewer.listen('/pursuit/tracking', PursuitTracking, TELEOP_QOS)
        viewer.listen('/wheel_odometry/odom', Odometry, TELEOP_QOS)
        graph.start()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not any(m.goal_reached
                                                      for m in viewer.get('/pursuit/tracking')):
            graph.check_alive()
            time.sleep(0.1)
        robot.stop()
        graph.stop()
        odometry = viewer.get('/wheel_odometry/odom')
    assert any(m.goal_reached for m in viewer.get('/pursuit/tracking'))
    pose = robot.sim.pose
    assert abs(pose.x) < 0.02 and pose.y == pytest.approx(0.12, abs=0.03)
    last = odometry[-1].pose.pose.position
    assert math.hypot(last.x - pose.x, last.y - pose.y) < 5e-3
