"""A stand-in for a small differential-drive robot under ros2_control, with that side's exact topic shapes,
holding the simulator's eq.-12 servos and kinematics (dr_ugv_sim.diff_drive), stepped at the controller
manager's rate in wall-clock time.

The shapes, from ros2_controllers (branch jazzy):

* joint_state_broadcaster (joint_state_broadcaster/src/joint_state_broadcaster.cpp): ``joint_states``,
  sensor_msgs/JointState, ``rclcpp::SystemDefaultsQoS()``; header stamped with the update's time,
  ``frame_id`` its parameter (default ``base_link``); name, position, velocity, effort of every joint (NaN,
  ``kUninitializedValue``, for an interface the joint lacks: here effort, the command interface);
* one forward_command_controller per wheel (forward_command_controller/src/forward_controllers_base.cpp):
  ``~/commands`` (so ``/<controller name>/commands``), std_msgs/Float64MultiArray,
  ``rclcpp::SystemDefaultsQoS()``; the newest command is held; one whose ``data`` size is not the number
  of its joints (one) is refused (an error, the held command kept);
* a motion-capture pose source: geometry_msgs/PoseStamped stamped with its capture time, sensor-data QoS
  (best effort), at its own rate.
"""
from __future__ import annotations

import math
import threading
import time

from geometry_msgs.msg import PoseStamped
from rclpy.qos import qos_profile_sensor_data, qos_profile_system_default
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from dr_ugv_sim.diff_drive import DiffDriveParams, DiffDriveSim

JOINTS = ('left_wheel_joint', 'right_wheel_joint')
CONTROLLERS = ('left_wheel_effort_controller', 'right_wheel_effort_controller')
UPDATE_RATE = 100.0        # Hz, the controller manager's
POSE_EVERY = 3             # updates per pose: 33 Hz


class StandInRobot:
    """The robot on ``node`` (a plain rclpy node, e.g. tests/dds/neighbours.ForeignNode's): its servos
    get the commanded voltage (effort, V, times ``1 / command_scale``) held between updates."""

    def __init__(self, node, pose_topic: str = '/mocap/robot/pose', command_scale: float = 1.0,
                 initial_yaw: float = math.pi / 2):
        from dr_ugv_sim.kinematics import Pose2D
        self.node = node
        self.scale = command_scale
        self.sim = DiffDriveSim(DiffDriveParams(period=1.0 / UPDATE_RATE,
                                                initial_pose=Pose2D(yaw=initial_yaw)))
        self.commands = [0.0, 0.0]
        self.refused = 0
        self.lock = threading.Lock()
        self.pub_joints = node.create_publisher(JointState, 'joint_states', qos_profile_system_default)
        self.pub_pose = node.create_publisher(PoseStamped, pose_topic, qos_profile_sensor_data)
        for j, name in enumerate(CONTROLLERS):
            node.create_subscription(Float64MultiArray, f'/{name}/commands',
                                     lambda msg, j=j: self._command(j, msg), qos_profile_system_default)
        self.speeds: list[tuple[float, float, float]] = []       # (wall time, left, right), per update
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _command(self, j: int, msg: Float64MultiArray) -> None:
        with self.lock:
            if len(msg.data) != 1:
                self.refused += 1
                return
            self.commands[j] = float(msg.data[0]) / self.scale

    def __enter__(self) -> StandInRobot:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def stop(self) -> None:
        self._stop.set()
        if self.thread.is_alive():
            self.thread.join(timeout=5)

    def _run(self) -> None:
        period = 1.0 / UPDATE_RATE
        start, n = time.monotonic(), 0
        while not self._stop.is_set():
            n += 1
            time.sleep(max(0.0, start + n * period - time.monotonic()))
            with self.lock:
                u = list(self.commands)
            state = self.sim.step(*u)
            now = self.node.get_clock().now().to_msg()
            js = JointState(name=list(JOINTS), position=[state.left.angle, state.right.angle],
                            velocity=[state.left.measured_speed, state.right.measured_speed],
                            effort=[math.nan, math.nan])
            js.header.stamp, js.header.frame_id = now, 'base_link'
            self.pub_joints.publish(js)
            self.speeds.append((time.monotonic(), state.left.speed, state.right.speed))
            if n % POSE_EVERY == 0:
                pose = PoseStamped()
                pose.header.stamp, pose.header.frame_id = now, 'odom'
                pose.pose.position.x, pose.pose.position.y = state.pose.x, state.pose.y
                pose.pose.orientation.z = math.sin(state.pose.yaw / 2)
                pose.pose.orientation.w = math.cos(state.pose.yaw / 2)
                self.pub_pose.publish(pose)
