"""pure_pursuit: the planner (dr_ugv_pursuit.pursuit) on the slow position samples.

It follows the path of ``path_file`` (default: the H path of sec. 7), published once on ``/path``
(nav_msgs/Path, transient local). It runs when a position sample arrives on ``/sensor/pose``, as in
the paper: one ``PurePursuit.update`` per sample, whose wheel-speed references go out on
``/wheel_speed_ref`` (sensor_msgs/JointState, velocity, rad/s) stamped with the sample's t_k, with the
carrot on ``/pursuit/lookahead_point`` and the tracking feedback on ``/pursuit/tracking``
(diagnostic_msgs/DiagnosticStatus: stamp_s, cross_track_error m (+ left), heading_error rad, progress m,
remaining_length m, v m/s, omega rad/s, path_index (segment), mode track|rotate|goal, goal_reached).
Between samples it publishes nothing: the wheel controllers hold the last references.

Every sample gets an answer stamped t_k, because the controllers wait for it: a NaN/inf pose is
rejected and counted and the last references are repeated; a pose older than ``max_pose_age`` by the
node clock (use_sim_time: /clock) is counted as stale and answered with zero references (stop). After
the goal the references are zero.
"""
from __future__ import annotations

import math
from pathlib import Path as FilePath

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import JointState

from dr_ugv_control.limits import PERIOD_S
from dr_ugv_control.share import resolve
from dr_ugv_pursuit.path import PathFileError, load_path
from dr_ugv_pursuit.pursuit import PurePursuit, PursuitParams
from dr_ugv_ros.convert import quaternion_to_yaw
from dr_ugv_ros.diagnostics import Counters
from dr_ugv_ros.inputs import PeriodInputs
from dr_ugv_ros.node import run_node
from dr_ugv_ros.params import ConfigError, Params
from dr_ugv_ros.periods import PeriodClock
from dr_ugv_ros.qos import LATEST_QOS, STREAM_QOS

__all__ = ['PurePursuitNode', 'main']

class PurePursuitNode(Node):
    """The pure_pursuit node (see the module doc)."""

    def __init__(self):
        super().__init__('pure_pursuit')
        p = Params(self)
        T = p.double('period', 0.1, 'fast period T, s (stamps are on its grid)', *PERIOD_S)
        path_file = p.string('path_file', 'package://dr_ugv_pursuit/paths/h_path.yaml',
                             'path YAML (dr_ugv_pursuit.path): package://<pkg>/<file> (installed) or a path, '
                             'relative to the working directory')
        self.max_age = p.double('max_pose_age', 0.5, 'a pose older than this by the node clock, s, stops the '
                                                    'robot (0 disables)', 0.0, 3600.0)
        self.joints = [p.string(f'{w}.joint', f'{w}_wheel_joint', 'joint name') for w in ('left', 'right')]
        diag = p.double('diagnostics_period', 1.0, 'counters on /diagnostics every this many s of stamps',
                        0.0, 3600.0)
        params = p.dataclass(PursuitParams)
        try:
            path = load_path(resolve(path_file, FilePath.cwd()))
        except (PathFileError, ValueError) as err:
            raise ConfigError(self.get_name(), f"parameter 'path_file': {err}") from None
        self.pursuit = PurePursuit(path, params)
        self.clock_ = PeriodClock(T)
        self.held = [0.0, 0.0]
        self.counters = Counters(self, self.clock_, diag, [
            'samples', 'rejected_nonfinite', 'rejected_out_of_order', 'rejected_off_grid', 'repeated',
            'stale'])
        self.inputs = PeriodInputs(('pose',), count=self.counters.inc)
        self.pub_ref = self.create_publisher(JointState, '/wheel_speed_ref', STREAM_QOS)
        self.pub_carrot = self.create_publisher(PointStamped, '/pursuit/lookahead_point', STREAM_QOS)
        self.pub_tracking = self.create_publisher(DiagnosticStatus, '/pursuit/tracking', STREAM_QOS)
        pub_path = self.create_publisher(Path, '/path', LATEST_QOS)
        msg = Path()
        msg.header.frame_id = path.frame_id
        for x, y in path.points:
            pose = PoseStamped()
            pose.header.frame_id = path.frame_id
            pose.pose.position.x, pose.pose.position.y = float(x), float(y)
            pose.pose.orientation.w = 1.0
            msg.poses.append(pose)
        pub_path.publish(msg)
        self.frame_id = path.frame_id
        self.create_subscription(PoseStamped, '/sensor/pose', self.on_pose, STREAM_QOS)
        self.get_logger().info(f'following {path_file} ({path.length:.2f} m) at {params.speed} m/s')

    def on_pose(self, msg: PoseStamped) -> None:
        if self.inputs.offer('pose', self.clock_.index(msg.header.stamp), msg) != 'new':
            return
        k, _ = self.inputs.take_latest()      # a pose comes on sample periods only: each is taken as it comes
        self.counters.inc('samples')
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
        else:
            cmd = self.pursuit.update(pos.x, pos.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
            self.publish_ref(k, [cmd.wheel_left, cmd.wheel_right])
            stamp = self.clock_.stamp(k)
            carrot = PointStamped()
            carrot.header.stamp = stamp
            carrot.header.frame_id = self.frame_id
            carrot.point.x, carrot.point.y = cmd.lookahead_point
            self.pub_carrot.publish(carrot)
            self.pub_tracking.publish(DiagnosticStatus(
                level=DiagnosticStatus.OK, name=f'{self.get_name()}/tracking', hardware_id='dr_ugv',
                message=cmd.mode.value, values=[KeyValue(key=key, value=repr(float(x))) for key, x in (
                    ('stamp_s', self.clock_.seconds(k)), ('cross_track_error', cmd.cross_track_error),
                    ('heading_error', cmd.heading_error), ('progress', cmd.progress),
                    ('remaining_length', cmd.remaining_length), ('v', cmd.v), ('omega', cmd.omega))] + [
                    KeyValue(key='path_index', value=str(int(cmd.segment))),
                    KeyValue(key='mode', value=cmd.mode.value),
                    KeyValue(key='goal_reached', value='true' if cmd.goal_reached else 'false')]))
        self.counters.tick(k)

    def publish_ref(self, k: int, wheels: list[float]) -> None:
        self.held = list(wheels)
        ref = JointState(name=self.joints, velocity=self.held)
        ref.header.stamp = self.clock_.stamp(k)
        self.pub_ref.publish(ref)


def main(args: list[str] | None = None) -> int:
    return run_node(PurePursuitNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
