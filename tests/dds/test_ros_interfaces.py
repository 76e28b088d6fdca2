"""The stack as a drop-in for another robot (issue 14): a path given at run time, the wheel loops driven
through /cmd_vel alone, pursuit settings changed while the planner runs. /plan and /cmd_vel come from
publishers with Nav2's and teleop's own QoS and types (neighbours.py), never the project's table."""
import math
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Path
from neighbours import PUBLISHERS, SUBSCRIBERS, ForeignNode
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from dr_ugv_base.share import resolve
from dr_ugv_bringup.stack import DEFAULT_PATH, stack
from dr_ugv_experiments.graph import Graph, Probe, domain_id
from dr_ugv_pursuit.path import Polyline, load_path
from dr_ugv_pursuit.pursuit import PurePursuit, PursuitParams
from dr_ugv_ros.periods import PeriodClock

CLOCK = PeriodClock(0.1)


def set_parameters(node_name: str, values: dict) -> list:
    """``ros2 param set`` for several values, one call each: the SetParametersResult of each."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id())
    node = rclpy.create_node('param_setter', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        client = AsyncParameterClient(node, node_name)
        assert client.wait_for_services(timeout_sec=20.0)
        results = []
        for name, value in values.items():
            future = client.set_parameters([Parameter(name, value=value)])
            executor.spin_until_future_complete(future, timeout_sec=20.0)
            results.append(future.result().results[0])
        return results
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


class PlannerAlone:
    """pure_pursuit alone; the probe plays /clock and the position sensor."""

    def __init__(self, probe: Probe, graph: Graph):
        self.probe, self.graph = probe, graph
        self.pose_pub, self.clock_pub = probe.publisher('/sensor/pose'), probe.publisher('/clock')
        probe.wait_for(lambda: min(self.pose_pub.get_subscription_count(),
                                   self.clock_pub.get_subscription_count()) > 0, 30, graph, 'the planner')

    def send(self, k: int, x: float, y: float, yaw: float) -> None:
        self.clock_pub.publish(Clock(clock=CLOCK.stamp(k)))
        n = len(self.probe.get('/wheel_speed_ref'))
        time.sleep(0.2)      # let the planner's clock take it
        pose = PoseStamped()
        pose.header.stamp, pose.header.frame_id = CLOCK.stamp(k), 'odom'
        pose.pose.position.x, pose.pose.position.y = x, y
        pose.pose.orientation.z, pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        self.pose_pub.publish(pose)
        self.probe.wait_for(lambda: len(self.probe.get('/wheel_speed_ref')) > n, 10, self.graph,
                            f'reference {k}')


def path_message(points, frame='odom', k=0) -> Path:
    msg = Path()
    msg.header.frame_id, msg.header.stamp = frame, CLOCK.stamp(k)
    for x, y in points:
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        msg.poses.append(pose)
    return msg


def test_the_planner_follows_a_path_published_at_run_time_from_its_stamp():
    line = [(0.0, 0.0), (1.0, 0.0)]
    topics = ['/wheel_speed_ref', '/path', '/diagnostics', '/cmd_vel']
    with Probe(topics, announce=False) as probe, \
            Graph(stack(nodes=('pure_pursuit',), probe=None,
                        overrides={'pure_pursuit': {'publish_cmd_vel': True}})) as graph:
        graph.start(probe)
        planner = PlannerAlone(probe, graph)
        planner.send(0, 0.0, 0.0, 0.0)
        nav2 = next(n for n in PUBLISHERS if n.topic == '/plan')        # volatile, depth 1
        plan_pub = probe.node.create_publisher(Path, 'plan', nav2.qos)
        probe.wait_for(lambda: plan_pub.get_subscription_count() > 0, 30, graph, 'the planner on /plan')
        # /plan keeps the latest path: one after the other, each taken before the next
        for msg in (path_message([(0.0, 0.0), (0.0, 0.0)]),                # a zero-length segment: refused
                    path_message(line, frame='map'),                        # another frame: refused
                    path_message(line, k=6)):                               # from t = 0.6 s on
            plan_pub.publish(msg)
            time.sleep(0.3)
        planner.send(3, 0.0, 0.0, 0.0)
        planner.send(6, 0.0, 0.0, 0.0)
        planner.send(30, 0.01, 0.0, 0.0)                                    # a new diagnostics second
        probe.wait_for(lambda: len(probe.get('/path')) >= 2, 10, graph, 'the new /path')
        probe.wait_for(lambda: len(probe.get('/diagnostics')) >= 2, 10, graph, 'diagnostics')
        refs, twists = probe.by_period('/wheel_speed_ref'), probe.by_period('/cmd_vel')
        paths, diagnostics = probe.get('/path'), probe.get('/diagnostics')
        graph.stop()
    old = PurePursuit(load_path(resolve(DEFAULT_PATH)))
    new = PurePursuit(Polyline(line))
    expected = {0: old.update(0.0, 0.0, 0.0), 3: old.update(0.0, 0.0, 0.0), 6: new.update(0.0, 0.0, 0.0),
                30: new.update(0.01, 0.0, 0.0)}
    for k, cmd in expected.items():
        assert refs[k].velocity == pytest.approx([cmd.wheel_left, cmd.wheel_right], abs=1e-12), k
        assert (twists[k].twist.linear.x, twists[k].twist.angular.z) == pytest.approx((cmd.v, cmd.omega),
                                                                                      abs=1e-12), k
    # the new path goes on the straight line: both wheels alike, unlike the H's first turn
    assert refs[6].velocity[0] == pytest.approx(refs[6].velocity[1])
    assert [(p.pose.position.x, p.pose.position.y) for p in paths[-1].poses] == line
    assert CLOCK.index(paths[-1].header.stamp) == 6
    counts = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
    assert (counts['paths'], counts['rejected_paths']) == ('1', '2')


def test_pursuit_settings_set_at_run_time_take_effect_and_bad_ones_are_refused_with_their_range():
    with Probe(['/wheel_speed_ref'], announce=False) as probe, \
            Graph(stack(nodes=('pure_pursuit',), probe=None)) as graph:
        graph.start(probe)
        planner = PlannerAlone(probe, graph)
        planner.send(0, 0.0, 0.0, math.pi / 2)
        ok, out_of_range, crossed, read_only = set_parameters('pure_pursuit', {
            'desired_linear_vel': 0.02, 'lookahead_dist': -1.0, 'rotate_exit_angle': 1.5,
            'wheel_radius': 0.05})
        planner.send(3, 0.0, 0.01, math.pi / 2)
        refs = probe.by_period('/wheel_speed_ref')
        graph.stop()
    assert ok.successful
    assert not out_of_range.successful and 'Min: 0.0, Max: 1000.0' in out_of_range.reason
    # within its own range, but not below rotate_enter_angle: the settings' own rule, naming the parameter
    assert not crossed.successful and "parameter 'rotate_exit_angle'" in crossed.reason
    assert 'rotate_enter_angle' in crossed.reason
    assert not read_only.successful and 'read-only' in read_only.reason
    core = PurePursuit(load_path(resolve(DEFAULT_PATH)))
    core.update(0.0, 0.0, math.pi / 2)
    core.params = PursuitParams(desired_linear_vel=0.02)
    cmd = core.update(0.0, 0.01, math.pi / 2)
    assert refs[3].velocity == pytest.approx([cmd.wheel_left, cmd.wheel_right], abs=1e-12)
    assert cmd.v == pytest.approx(0.02)


CMD_VEL = [n for n in PUBLISHERS if n.topic == '/cmd_vel' and 'stamped:=true' not in n.who]


@pytest.mark.parametrize('neighbour', CMD_VEL, ids=lambda n: n.who)
def test_the_wheel_loops_driven_only_through_cmd_vel_reach_the_commanded_wheel_speeds(neighbour):
    """Nav2's controller_server (Twist by default in Jazzy, TwistStamped with enable_stamped_cmd_vel) and
    teleop_twist_keyboard, each with its own QoS; the bridge takes TwistStamped by default, as
    diff_drive_controller does, and Twist with enable_stamped_cmd_vel:=false, as Nav2 names it."""
    v, omega = 0.02, 0.1
    r, b = 0.035, 0.15                                   # config/common.yaml
    expected = [(v - omega * b / 2) / r, (v + omega * b / 2) / r]
    stamped = neighbour.type == 'geometry_msgs/msg/TwistStamped'
    names = ('diff_drive_sim', 'sensor_gate', 'left_wheel_controller', 'right_wheel_controller',
             'cmd_vel_bridge')
    specs = stack('mbdr', nodes=names, probe=None, overrides={
        'diff_drive_sim': {'lockstep': False}, 'cmd_vel_bridge': {'enable_stamped_cmd_vel': stamped}})
    rviz = SUBSCRIBERS[0]
    with ForeignNode('teleop') as teleop, Graph(specs, use_sim_time=False, lockstep=False) as graph:
        graph.start()
        teleop.listen('joint_states', JointState, rviz.qos)
        cmd_pub = teleop.node.create_publisher(TwistStamped if stamped else Twist, 'cmd_vel', neighbour.qos)
        deadline = time.monotonic() + 30
        # the bridge hears the planner, and the simulator runs (a graph's nodes come up one by one: drive
        # from then on, so that the wheels settle within the drive)
        while (cmd_pub.get_subscription_count() == 0 or len(teleop.get('joint_states')) < 5) \
                and time.monotonic() < deadline:
            graph.check_alive()
            time.sleep(0.05)

        def last(n: int) -> np.ndarray:
            return np.array([m.velocity[:2] for m in teleop.get('joint_states')[-n:]])

        def acting() -> bool:                           # both wheels get a voltage from their loops
            states = teleop.get('joint_states')
            return bool(states) and all(e != 0.0 for e in states[-1].effort[:2])

        # a planner at 10 Hz, unstamped (stamp 0: now); timed from when both loops act on their wheels
        # (each endpoint pair matches on its own: under load a topic's first commands may reach nobody)
        # A loop that starts later than the other (under load) crosses the dead zone with its integrator
        # wound up (no anti-windup: guide, Known limits) and overshoots for seconds: drive until the last
        # second's mean is the commanded speeds, for 4 s at least and at most 15 s after both act.
        start = None
        while True:
            twist = Twist()
            twist.linear.x, twist.angular.z = v, omega
            cmd_pub.publish(TwistStamped(twist=twist) if stamped else twist)
            time.sleep(0.1)
            if start is None and acting():
                start = time.monotonic()
            assert start is not None or time.monotonic() < deadline + 30, 'the loops never acted'
            driven = last(10)                                # the last second
            if start is not None and time.monotonic() - start >= 4.0 and (
                    driven.mean(axis=0) == pytest.approx(expected, rel=0.03)
                    or time.monotonic() - start > 15.0):
                break
        trace = last(50)
        time.sleep(2.0)                                  # 0.5 s timeout, then the loops settle
        stopped = last(5)
        results = graph.stop()
    failed = {n: r.stderr[-2000:] for n, r in results.items() if r.returncode != 0}
    assert not failed, failed                            # every node ran to the end and stopped cleanly
    assert driven.mean(axis=0) == pytest.approx(expected, rel=0.03), trace
    assert np.abs(stopped).max() < 0.05
