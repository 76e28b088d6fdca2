"""The planner's ``follow_path`` action driven as Nav2's bt_navigator or a script drives a controller server:
an rclpy ActionClient of nav2_msgs/action/FollowPath, on rclpy's own executor in this process, the graph in
another. A goal is followed with feedback, preempted by a new goal (aborted), cancelled (the robot stops),
reached (succeeded, error_code NONE); a path that cannot be followed is aborted with INVALID_PATH."""
import math
import threading
import time

import rclpy
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped
from nav2_msgs.action import FollowPath
from nav_msgs.msg import Path
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rosbags.typesys import Stores, get_typestore
from typehashes import advertised, rosidl_hashes

from dr_ugv_bag.types import typestore
from dr_ugv_bringup.stack import stack
from dr_ugv_experiments.graph import Graph, Probe, domain_id

JAZZY = get_typestore(Stores.ROS2_JAZZY)
FEEDBACK = 'nav2_msgs/action/FollowPath_FeedbackMessage'


def path(points, frame='odom') -> Path:
    msg = Path()
    msg.header.frame_id = frame
    for x, y in points:
        pose = PoseStamped()
        pose.header.frame_id = frame
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def done(future, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while not future.done():
        assert time.monotonic() < deadline, f'no {what} within {timeout} s'
        time.sleep(0.02)
    return future.result()


class Goal:
    """One goal sent: its handle, the feedback it got, its result."""

    def __init__(self, client: ActionClient, points, frame='odom'):
        self.feedback: list[FollowPath.Feedback] = []
        sent = client.send_goal_async(FollowPath.Goal(path=path(points, frame)),
                                      feedback_callback=lambda m: self.feedback.append(m.feedback))
        self.handle = done(sent, 30, 'goal response')
        assert self.handle.accepted
        self.result = self.handle.get_result_async()

    def wait_feedback(self, n: int, timeout: float = 60) -> None:
        deadline = time.monotonic() + timeout
        while len(self.feedback) < n:
            assert time.monotonic() < deadline, f'{len(self.feedback)} of {n} feedback messages'
            time.sleep(0.02)

    def outcome(self, timeout: float = 60):
        r = done(self.result, timeout, 'result')
        return r.status, r.result


def test_goals_are_followed_preempted_cancelled_reached_and_refused():
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id(),
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node('bt_navigator', context=context)
    client = ActionClient(node, FollowPath, 'follow_path')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    overrides = {'pure_pursuit': {'path_file': ''}, 'diff_drive_sim': {'duration': 900.0}}
    try:
        with Probe(['/odom', '/wheel_speed_ref'], announce=False) as probe, \
                Graph(stack('mbdr', overrides=overrides)) as graph:
            graph.start(probe)
            assert client.wait_for_server(timeout_sec=30)
            # the stand-ins announce Jazzy's types: /tf as rosbags' Jazzy store hashes it, the feedback as
            # rosidl hashed the installed definition, the stack's own as a bag's schema has them
            # (tests/unit/test_interface_packages.py ties each to its reference)
            wheel_command = typestore().hash_rihs01('dr_ugv_msgs/msg/WheelCommand')
            for topic, want in (('/tf', JAZZY.hash_rihs01('tf2_msgs/msg/TFMessage')),
                                ('/left/voltage_cmd', wheel_command),
                                ('/follow_path/_action/feedback',
                                 rosidl_hashes('nav2_msgs', 'action', 'FollowPath')[FEEDBACK])):
                probe.wait_for(lambda topic=topic: advertised(probe.node, topic), 30, graph, topic)
                assert advertised(probe.node, topic) == {want}, topic
            # no path yet: the robot stands still
            probe.wait_for(lambda: len(probe.get('/wheel_speed_ref')) >= 3, 30, graph, 'references')
            assert all(list(m.velocity) == [0.0, 0.0] for m in probe.get('/wheel_speed_ref'))

            a = Goal(client, [(0.0, 0.0), (0.0, 2.0)])     # 2 m north, from where the robot stands
            a.wait_feedback(20)
            left = [f.distance_to_goal for f in a.feedback]
            assert 1.5 < left[0] <= 2.0 + 1e-6 and left[-1] < left[0]
            assert all(0.0 <= f.speed <= 0.031 for f in a.feedback)    # desired_linear_vel 0.03 m/s

            here = probe.get('/odom')[-1].pose.pose.position
            b = Goal(client, [(here.x, here.y), (here.x, here.y + 0.5)])
            status, result = a.outcome()
            assert status == GoalStatus.STATUS_ABORTED and result.error_code == FollowPath.Result.NONE
            b.wait_feedback(3)
            assert max(f.distance_to_goal for f in b.feedback) <= 0.5 + 1e-6
            cancel = done(b.handle.cancel_goal_async(), 30, 'cancel response')
            assert len(cancel.goals_canceling) == 1
            status, _ = b.outcome()
            assert status == GoalStatus.STATUS_CANCELED
            n = len(probe.get('/wheel_speed_ref'))
            probe.wait_for(lambda: len(probe.get('/wheel_speed_ref')) >= n + 3, 30, graph, 'references')
            assert list(probe.get('/wheel_speed_ref')[-1].velocity) == [0.0, 0.0]   # stopped

            odom = probe.get('/odom')[-1].pose.pose
            yaw = 2 * math.atan2(odom.orientation.z, odom.orientation.w)
            x, y = odom.position.x, odom.position.y
            c = Goal(client, [(x, y), (x + 0.05 * math.cos(yaw), y + 0.05 * math.sin(yaw))])
            status, result = c.outcome(120)
            assert status == GoalStatus.STATUS_SUCCEEDED and result.error_code == FollowPath.Result.NONE
            assert c.feedback and c.feedback[-1].distance_to_goal < 0.05

            for points, frame, why in (([(x, y)], 'odom', 'n >= 2'), ([(x, y), (x, y + 1)], 'map', "'map'")):
                status, result = Goal(client, points, frame).outcome()
                assert status == GoalStatus.STATUS_ABORTED
                assert result.error_code == FollowPath.Result.INVALID_PATH and why in result.error_msg
            results = graph.stop()
        assert {n: r.returncode for n, r in results.items()} == dict.fromkeys(results, 0)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
