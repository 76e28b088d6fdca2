"""wheel_odometry: the robot's odometry from its wheels, as ros2_controllers' diff_drive_controller gives it.

Subscribes ``/joint_states`` (sensor_msgs/JointState: the simulator's, or a ros2_control
joint_state_broadcaster's) and, per message, updates dr_ugv_control.odometry.WheelOdometry from the joints
named ``left_wheel_names`` / ``right_wheel_names`` (the mean of each side, as diff_drive_controller; their
``position``, or ``velocity`` with ``position_feedback: false``). Publishes ``~/odom`` (nav_msgs/Odometry,
``odom_frame_id`` → ``base_frame_id``, the pose and twist covariances from ``pose_covariance_diagonal`` and
``twist_covariance_diagonal``), stamped as the joint states, and, with ``enable_odom_tf``, the same pose
as ``odom → base_link`` on ``/tf``. diff_drive_controller's parameter names throughout.

With ``pose_correction``, each position sample on ``/sensor/pose`` (the slow sensor's, through the gate)
replaces the pose at the first joint-state update stamped after it, before that update's wheel travel is
added (dr_ugv_control.odometry). A joint state without the named joints, or with a NaN/inf value, is
rejected and counted (the pose is held and still published, so that each period has its odometry).

In the simulation graph it runs without the correction and without /tf (the simulator's ground truth owns
``odom → base_link``), from the simulator's initial pose (``initial_pose.*``), on ``/wheel_odometry/odom``,
recorded beside the ground truth: ``dr-ugv bag report`` gives its drift. On a robot: ``pose_correction:
true``, ``enable_odom_tf: true``, and remap ``~/odom`` to what Nav2 reads (``odom``).
"""
from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState

from dr_ugv_base.limits import WHEEL_M
from dr_ugv_control.odometry import OdometryParams, WheelOdometry
from dr_ugv_ros.convert import quaternion_to_yaw, yaw_to_quaternion
from dr_ugv_ros.diagnostics import Counters
from dr_ugv_ros.endpoints import publisher, subscription
from dr_ugv_ros.node import follow_no_clock, node_main
from dr_ugv_ros.params import Params
from dr_ugv_ros.periods import PeriodClock, stamp_seconds

__all__ = ['WheelOdometryNode', 'main']


class WheelOdometryNode(Node):
    """The wheel_odometry node (see the module doc)."""

    def __init__(self, **kwargs):
        super().__init__('wheel_odometry', **kwargs)
        follow_no_clock(self, 'the odometry reads no clock: its time is the stamps of /joint_states')
        p = Params(self)
        self.sides = [p.strings(f'{w}_wheel_names', f'the {w} wheels\' joints (their mean is used)')
                      or [f'{w}_wheel_joint'] for w in ('left', 'right')]
        params = OdometryParams(
            wheel_separation=p.double('wheel_separation', 0.15, 'wheel separation, m', *WHEEL_M,
                                      low_open=True),
            wheel_radius=p.double('wheel_radius', 0.035, 'wheel radius, m', *WHEEL_M, low_open=True),
            wheel_separation_multiplier=p.double('wheel_separation_multiplier', 1.0, 'calibration factor',
                                                 0.0, 10.0, low_open=True),
            left_wheel_radius_multiplier=p.double('left_wheel_radius_multiplier', 1.0, 'calibration factor',
                                                  0.0, 10.0, low_open=True),
            right_wheel_radius_multiplier=p.double('right_wheel_radius_multiplier', 1.0, 'calibration factor',
                                                   0.0, 10.0, low_open=True),
            velocity_rolling_window_size=p.integer('velocity_rolling_window_size', 10, 'updates the twist is '
                                                   'the rolling mean of', 1, 10_000),
            position_feedback=p.boolean('position_feedback', True, 'true: from the joints\' position; '
                                        'false: their velocity'))
        self.odom_frame = p.string('odom_frame_id', 'odom', 'the odometry frame')
        self.base_frame = p.string('base_frame_id', 'base_link', 'the robot\'s frame')
        covariance = {kind: p.doubles(f'{kind}_covariance_diagonal', [0.0] * 6, f'the {kind} covariance\'s '
                                      'diagonal: x, y, z, roll, pitch, yaw') for kind in ('pose', 'twist')}
        for kind, diagonal in covariance.items():
            if len(diagonal) != 6 or min(diagonal) < 0:
                raise p.error(f'{kind}_covariance_diagonal', f'must be 6 variances >= 0, got {diagonal}')
        tf = p.boolean('enable_odom_tf', True, f'publish {self.odom_frame} -> {self.base_frame} on /tf')
        correct = p.boolean('pose_correction', False, 'each position sample on /sensor/pose replaces the '
                            'pose')
        T = p.double('period', 0.1, 'fast period T, s (of the /diagnostics counters)', 1e-4, 10.0)
        diag = p.double('diagnostics_period', 1.0, 'counters on /diagnostics every this many s of stamps',
                        0.0, 3600.0)
        start = [p.double(f'initial_pose.{a}', 0.0, f'the pose it starts from in {self.odom_frame}, {a}, {u} '
                          '(diff_drive_controller: 0)') for a, u in (('x', 'm'), ('y', 'm'), ('yaw', 'rad'))]
        self.odometry = WheelOdometry(params, *start)
        self.pending: tuple[float, float, float, float] | None = None     # a position sample: t, x, y, yaw
        self.clock_ = PeriodClock(T)
        self.counters = Counters(self, self.clock_, diag, ['updates', 'rejected_nonfinite', 'missing_joints',
                                                           'corrections'])
        # one message, its frames and covariances set once (an array field costs a conversion per assignment)
        self.out = Odometry()
        self.out.header.frame_id, self.out.child_frame_id = self.odom_frame, self.base_frame
        self.out.pose.covariance, self.out.twist.covariance = (
            [diag[i] if i == j else 0.0 for i in range(6) for j in range(6)]
            for diag in (covariance['pose'], covariance['twist']))
        self.pub_odom = publisher(self, '/wheel_odometry/odom', Odometry)
        self.pub_tf = self._tf_publisher() if tf else None
        subscription(self, '/joint_states', JointState, self.on_joints)
        if correct:
            subscription(self, '/sensor/pose', PoseStamped, self.on_pose)
        self.get_logger().info(f'odometry of {self.sides[0]} and {self.sides[1]}'
                               f'{", corrected by /sensor/pose" if correct else ""}')

    def _tf_publisher(self):
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:           # tf2_msgs not installed: the odometry goes on without /tf
            self.get_logger().warn('tf2_msgs is not installed: no /tf')
            return None
        self.tf_type = TFMessage
        return publisher(self, '/tf', TFMessage)

    def _side(self, msg: JointState, names: list[str]) -> float | None:
        values = msg.position if self.odometry.params.position_feedback else msg.velocity
        try:
            picked = [float(values[msg.name.index(n)]) for n in names]
        except (ValueError, IndexError):
            self.counters.inc('missing_joints')
            return None
        if not all(math.isfinite(v) for v in picked):
            self.counters.inc('rejected_nonfinite')
            return None
        return sum(picked) / len(picked)

    def on_pose(self, msg: PoseStamped) -> None:
        p, q = msg.pose, msg.pose.orientation
        values = (stamp_seconds(msg.header.stamp), p.position.x, p.position.y,
                  quaternion_to_yaw(q.x, q.y, q.z, q.w))
        if all(math.isfinite(v) for v in values):
            self.pending = values
        else:
            self.counters.inc('rejected_nonfinite')

    def on_joints(self, msg: JointState) -> None:
        t = stamp_seconds(msg.header.stamp)
        odo = self.odometry
        if self.pending is not None and self.pending[0] < t:
            odo.correct(*self.pending[1:])
            self.pending = None
            self.counters.inc('corrections')
        left, right = (self._side(msg, names) for names in self.sides)
        if left is not None and right is not None and odo.update(left, right, t):
            self.counters.inc('updates')
        self._publish(msg.header.stamp)
        k = self.clock_.index(msg.header.stamp)
        if k is not None:
            self.counters.tick(k)

    def _publish(self, stamp) -> None:
        odo, out = self.odometry, self.out
        out.header.stamp = stamp
        out.pose.pose.position.x, out.pose.pose.position.y = odo.x, odo.y
        q = out.pose.pose.orientation
        q.x, q.y, q.z, q.w = yaw_to_quaternion(odo.heading)
        out.twist.twist.linear.x, out.twist.twist.angular.z = odo.linear, odo.angular
        self.pub_odom.publish(out)
        if self.pub_tf is not None:
            tf = TransformStamped()
            tf.header, tf.child_frame_id = out.header, self.base_frame
            tf.transform.translation.x, tf.transform.translation.y = odo.x, odo.y
            tf.transform.rotation = out.pose.pose.orientation
            self.pub_tf.publish(self.tf_type(transforms=[tf]))


main = node_main(WheelOdometryNode)


if __name__ == '__main__':
    raise SystemExit(main())
