"""pure_pursuit: the planner (dr_ugv_pursuit.pursuit) on the slow position samples.

It follows the path of ``path_file`` (default: the H path of sec. 7; empty: none, the robot stands still
until it gets one), published once on ``/path`` (nav_msgs/Path, transient local). It runs when a position
sample arrives on ``/sensor/pose``, as in the paper: one ``PurePursuit.update`` per sample, whose
wheel-speed references go out on ``/wheel_speed_ref`` (sensor_msgs/JointState, velocity, rad/s) stamped with
the sample's t_k, with the carrot on ``/pursuit/lookahead_point`` and the tracking feedback on
``/pursuit/tracking`` (dr_ugv_msgs/PursuitTracking stamped t_k: cross-track and heading error, progress,
remaining length, v, omega, path index, mode, goal reached). Between samples it
publishes nothing: the wheel controllers hold the last references. With ``publish_cmd_vel`` it also
publishes the body twist (v, omega) on ``/cmd_vel`` (geometry_msgs/TwistStamped, ``base_link``), so that it
can drive another robot's velocity interface.

A new path at run time: a nav_msgs/Path on ``/plan`` (in the path's frame, at least two distinct points),
followed from the first position sample stamped at or after the path's stamp (at once for a zero stamp):
a slow-grid boundary, so a period never mixes two paths. The planner starts over on it (progress, cusps,
goal) and republishes ``/path``. A path it cannot follow is rejected with a warning and counted.
The same through the ``follow_path`` action (nav2_msgs/action/FollowPath, as Nav2's controller_server;
dr_ugv_pursuit.nodes.follow_path): a goal's path is followed from the next position sample, with feedback
at each sample, until the goal (succeeded), a new goal or a path on /plan (aborted), or a cancel (the
robot stops).

The pursuit settings (all but the wheel geometry) may be set while the node runs (``ros2 param set``):
rclpy checks each against the range of its descriptor, the planner against the settings' own rules
(dr_ugv_pursuit.pursuit.PursuitParams); they apply from the next position sample.

Every sample gets an answer stamped t_k, because the controllers wait for it: a NaN/inf pose is
rejected and counted and the last references are repeated; a pose older than ``max_pose_age`` by the
node clock (use_sim_time: /clock) is counted as stale and answered with zero references (stop). After
the goal the references are zero.

A managed node (dr_ugv_ros.lifecycle): deactivated, it sends zero references, aborts a follow_path goal and
rejects new ones until it is active again.
"""
from __future__ import annotations

import math
from pathlib import Path as FilePath

from geometry_msgs.msg import PointStamped, PoseStamped, TwistStamped
from nav_msgs.msg import Path
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from dr_ugv_base.limits import PERIOD_S
from dr_ugv_base.share import resolve
from dr_ugv_msgs.msg import PursuitTracking
from dr_ugv_pursuit.nodes.follow_path import FollowPathServer
from dr_ugv_pursuit.path import PathFileError, Polyline, load_path
from dr_ugv_pursuit.pursuit import MODES, PurePursuit, PursuitParams
from dr_ugv_ros.convert import quaternion_to_yaw
from dr_ugv_ros.diagnostics import Counters
from dr_ugv_ros.endpoints import publisher, subscription
from dr_ugv_ros.inputs import PeriodInputs
from dr_ugv_ros.lifecycle import ManagedNode
from dr_ugv_ros.node import node_main
from dr_ugv_ros.params import ConfigError, Params
from dr_ugv_ros.periods import PeriodClock, stamp_ns

__all__ = ['PurePursuitNode', 'main']

class PurePursuitNode(ManagedNode):
    """The pure_pursuit node (see the module doc)."""

    def __init__(self, **kwargs):
        super().__init__('pure_pursuit', **kwargs)

    def configure(self, p: Params) -> None:
        T = p.double('period', 0.1, 'fast period T, s (stamps are on its grid)', *PERIOD_S)
        path_file = p.string('path_file', 'package://dr_ugv_pursuit/paths/h_path.yaml',
                             'path YAML (dr_ugv_pursuit.path): package://<pkg>/<file> (installed) or a path, '
                             'relative to the working directory; empty: wait for a path (/plan, follow_path)')
        self.frame_id = p.string('frame_id', 'odom', 'the frame the robot is tracked in (REP-105), when '
                                 'path_file is empty (else the path file\'s)')
        self.max_age = p.double('max_pose_age', 0.5, 'a pose older than this by the node clock, s, stops the '
                                                    'robot (0 disables)', 0.0, 3600.0)
        self.joints = [p.string(f'{w}.joint', f'{w}_wheel_joint', 'joint name') for w in ('left', 'right')]
        diag = p.double('diagnostics_period', 1.0, 'counters on /diagnostics every this many s of stamps',
                        0.0, 3600.0)
        self.cmd_vel = p.boolean('publish_cmd_vel', False, 'also publish the body twist on /cmd_vel')
        self.base_frame = p.string('base_frame_id', 'base_link', 'the frame of /cmd_vel (REP-105)')
        self.params = p
        self.pursuit_params = p.dataclass(PursuitParams)
        p.on_set(self._retune)
        try:
            path = load_path(resolve(path_file, FilePath.cwd())) if path_file else None
        except (PathFileError, ValueError) as err:
            raise ConfigError(self.get_name(), f"parameter 'path_file': {err}") from None
        self.pursuit = PurePursuit(path, self.pursuit_params) if path else None      # None: stand still
        self.clock_ = PeriodClock(T)
        self.held = [0.0, 0.0]
        self.k_last: int | None = None       # the newest sample answered
        self.counters = Counters(self, self.clock_, diag, [
            'samples', 'rejected_nonfinite', 'rejected_out_of_order', 'rejected_off_grid', 'repeated',
            'stale', 'paths', 'rejected_paths'])
        # (stamp ns, path, from the action) of a path to follow from the first sample at or after its stamp
        self.next_path: tuple[int, Polyline, bool] | None = None
        self.inputs = PeriodInputs(('pose',), count=self.counters.inc)
        self.pub_ref = publisher(self, '/wheel_speed_ref', JointState)
        self.pub_carrot = publisher(self, '/pursuit/lookahead_point', PointStamped)
        self.pub_tracking = publisher(self, '/pursuit/tracking', PursuitTracking)
        self.pub_cmd_vel = publisher(self, '/cmd_vel', TwistStamped)
        self.pub_path = publisher(self, '/path', Path)
        if path:
            self.publish_path(path)
            self.frame_id = path.frame_id
        subscription(self, '/sensor/pose', PoseStamped, self.on_pose)
        subscription(self, '/plan', Path, self.on_plan)
        self.action = FollowPathServer(self, self.take_goal)
        self.get_logger().info(f'following {path_file} ({path.length:.2f} m) at '
                               f'{self.pursuit_params.desired_linear_vel} m/s' if path else
                               'waiting for a path on /plan or follow_path')

    def _retune(self, changes: dict) -> None:
        self.pursuit_params = self.params.updated(self.pursuit_params, changes)
        if self.pursuit is not None:
            self.pursuit.params = self.pursuit_params

    def publish_path(self, path: Polyline, stamp=None) -> None:
        msg = Path()
        msg.header.frame_id = path.frame_id
        if stamp is not None:
            msg.header.stamp = stamp
        for x, y in path.points:
            pose = PoseStamped()
            pose.header.frame_id = path.frame_id
            pose.pose.position.x, pose.pose.position.y = float(x), float(y)
            pose.pose.orientation.w = 1.0
            msg.poses.append(pose)
        self.pub_path.publish(msg)

    def polyline(self, msg: Path) -> Polyline:
        """The path of ``msg``; ValueError for one that cannot be followed."""
        points = [(q.pose.position.x, q.pose.position.y) for q in msg.poses]
        frame = msg.header.frame_id or self.frame_id
        if frame != self.frame_id:
            raise ValueError(f'its frame is {frame!r}, the robot is tracked in {self.frame_id!r}')
        return Polyline(points, frame)

    def on_plan(self, msg: Path) -> None:
        try:
            path = self.polyline(msg)
        except ValueError as err:
            self.counters.inc('rejected_paths')
            self.get_logger().warn(f'/plan rejected: {err}')
            return
        self.next_path = (stamp_ns(msg.header.stamp), path, False)

    def take_goal(self, msg: Path) -> None:
        """A follow_path goal's path, followed from the next sample (ValueError: it cannot be)."""
        try:
            self.next_path = (0, self.polyline(msg), True)
        except ValueError:
            self.counters.inc('rejected_paths')
            raise

    def on_pose(self, msg: PoseStamped) -> None:
        if self.inputs.offer('pose', self.clock_.index(msg.header.stamp), msg) != 'new':
            return
        k, _ = self.inputs.take_latest()      # a pose comes on sample periods only: each is taken as it comes
        self.counters.inc('samples')
        if self.action.cancel_requested():
            self.action.canceled()
            self.pursuit = None
            if self.next_path is not None and self.next_path[2]:
                self.next_path = None
        if self.next_path is not None and k * self.clock_.period_ns >= self.next_path[0]:
            _, path, from_goal = self.next_path
            self.next_path = None
            if not from_goal:
                self.action.replaced()
            self.pursuit = PurePursuit(path, self.pursuit_params)
            self.counters.inc('paths')
            self.publish_path(path, self.clock_.stamp(k))
            self.get_logger().info(f'new path from {"follow_path" if from_goal else "/plan"} '
                                   f'({path.length:.2f} m), from t = {self.clock_.seconds(k):.3f} s')
        q, pos = msg.pose.orientation, msg.pose.position
        values = (pos.x, pos.y, q.x, q.y, q.z, q.w)
        age = (self.get_clock().now().nanoseconds - k * self.clock_.period_ns) * 1e-9
        if not all(math.isfinite(v) for v in values):
            self.counters.inc('rejected_nonfinite')
            self.publish_ref(k, self.held)
        elif self.max_age > 0 and age > self.max_age:
            self.counters.inc('stale')
            self.get_logger().warn(f'pose sampled at {self.clock_.seconds(k):.3f} s is {age:.3g} s old: stop')
            self.publish_ref(k, [0.0, 0.0])
        elif self.pursuit is None:       # no path (yet, or a cancel): stand still
            self.publish_ref(k, [0.0, 0.0])
        else:
            cmd = self.pursuit.update(pos.x, pos.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
            if self.action.following:
                self.action.feedback(cmd.remaining_length, cmd.v)
                if cmd.goal_reached:
                    self.action.succeed()
            self.publish_ref(k, [cmd.wheel_left, cmd.wheel_right])
            stamp = self.clock_.stamp(k)
            carrot = PointStamped()
            carrot.header.stamp = stamp
            carrot.header.frame_id = self.frame_id
            carrot.point.x, carrot.point.y = cmd.lookahead_point
            self.pub_carrot.publish(carrot)
            if self.cmd_vel:
                twist = TwistStamped()
                twist.header.stamp, twist.header.frame_id = stamp, self.base_frame
                twist.twist.linear.x, twist.twist.angular.z = float(cmd.v), float(cmd.omega)
                self.pub_cmd_vel.publish(twist)
            self.pub_tracking.publish(PursuitTracking(
                header=Header(stamp=stamp, frame_id=self.frame_id), cross_track_error=cmd.cross_track_error,
                heading_error=cmd.heading_error, progress=cmd.progress, remaining_length=cmd.remaining_length,
                linear_velocity=float(cmd.v), angular_velocity=float(cmd.omega), path_index=int(cmd.segment),
                mode=MODES.index(cmd.mode), goal_reached=bool(cmd.goal_reached)))
        self.counters.tick(k)

    def stand_still(self) -> None:
        """Zero references stamped the period after the newest sample answered, or the node clock's next
        period (the wheel loops use them from there); a follow_path goal is aborted, as Nav2's
        controller_server does when deactivated."""
        self.action.abort('the controller was deactivated')
        k = self.clock_.floor_index(self.get_clock().now().nanoseconds) + 1
        self.publish_ref(k if self.k_last is None else max(k, self.k_last + 1), [0.0, 0.0])

    def publish_ref(self, k: int, wheels: list[float]) -> None:
        self.k_last = k
        self.held = list(wheels)
        ref = JointState(name=self.joints, velocity=self.held)
        ref.header.stamp = self.clock_.stamp(k)
        self.pub_ref.publish(ref)


main = node_main(PurePursuitNode)


if __name__ == '__main__':
    raise SystemExit(main())
