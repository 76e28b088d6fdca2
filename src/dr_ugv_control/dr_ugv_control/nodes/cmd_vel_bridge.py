"""cmd_vel_bridge: drive the dual-rate wheel loops from any planner's velocity command.

Subscribes ``/cmd_vel`` (geometry_msgs/TwistStamped; geometry_msgs/Twist with
``enable_stamped_cmd_vel: false``, as Nav2's option) and publishes ``/wheel_speed_ref``
(sensor_msgs/JointState, velocity, rad/s) through dr_ugv_control.cmd_vel: diff-drive inverse kinematics
with diff_drive_controller's ``wheel_radius``, ``wheel_separation`` and ``cmd_vel_timeout``, the
references stamped on the fast grid (the first period at or after the command's stamp; a zero stamp, or an
unstamped Twist: the node clock's now). A check every T by the node clock (use_sim_time: /clock) sends zero
references once the newest command is older than ``cmd_vel_timeout``; so does a deactivation
(dr_ugv_ros.lifecycle: a managed node). Run the wheel controllers with
``reference_mode: latest`` to follow it. A NaN/inf command is rejected and counted; the references held.
"""
from __future__ import annotations

from geometry_msgs.msg import Twist, TwistStamped
from sensor_msgs.msg import JointState

from dr_ugv_base.limits import PERIOD_S
from dr_ugv_control.cmd_vel import CmdVelFrontEnd, CmdVelParams, WheelReference
from dr_ugv_ros.diagnostics import Counters
from dr_ugv_ros.endpoints import publisher, subscription
from dr_ugv_ros.interfaces import WHEELS
from dr_ugv_ros.lifecycle import ManagedNode
from dr_ugv_ros.node import node_main
from dr_ugv_ros.params import Params
from dr_ugv_ros.periods import PeriodClock, stamp_seconds

__all__ = ['CmdVelBridgeNode', 'main']


class CmdVelBridgeNode(ManagedNode):
    """The cmd_vel_bridge node (see the module doc)."""

    def __init__(self, **kwargs):
        super().__init__('cmd_vel_bridge', **kwargs)

    def configure(self, p: Params) -> None:
        self.params = p
        T = p.double('period', 0.1, 'fast period T of the wheel loops, s (the references are stamped on its '
                                    'grid)', *PERIOD_S)
        stamped = p.boolean('enable_stamped_cmd_vel', True, 'true: /cmd_vel is TwistStamped; false: Twist')
        self.joints = [p.string(f'{w}.joint', f'{w}_wheel_joint', 'joint name') for w in WHEELS]
        diag = p.double('diagnostics_period', 1.0, 'counters on /diagnostics every this many s of stamps',
                        0.0, 3600.0)
        self.front = CmdVelFrontEnd(p.dataclass(CmdVelParams), T)
        p.on_set(self._retune)
        self.clock_ = PeriodClock(T)
        self.counters = Counters(self, self.clock_, diag, ['commands', 'rejected_nonfinite', 'timeouts'])
        self.pub_ref = publisher(self, '/wheel_speed_ref', JointState)
        if stamped:
            subscription(self, '/cmd_vel', TwistStamped, self.on_stamped)
        else:
            subscription(self, '/cmd_vel', Twist, self.on_twist)
        self.create_timer(T, self.check_timeout)
        self.get_logger().info(f'/cmd_vel ({"TwistStamped" if stamped else "Twist"}) -> /wheel_speed_ref, '
                               f'T = {T} s, timeout {self.front.params.cmd_vel_timeout} s')

    def _retune(self, changes: dict) -> None:
        self.front.params = self.params.updated(self.front.params, changes)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_stamped(self, msg: TwistStamped) -> None:
        t = stamp_seconds(msg.header.stamp)
        self._command(t if t > 0 else self._now(), msg.twist)

    def on_twist(self, msg: Twist) -> None:
        self._command(self._now(), msg)

    def _command(self, t: float, twist: Twist) -> None:
        try:
            ref = self.front.command(t, twist.linear.x, twist.angular.z)
        except ValueError:
            self.counters.inc('rejected_nonfinite')
            return
        self.counters.inc('commands')
        self._publish(ref)

    def check_timeout(self) -> None:
        ref = self.front.expire(self._now())
        if ref is not None:
            self.counters.inc('timeouts')
            self.get_logger().warn(f'no /cmd_vel for {self.front.params.cmd_vel_timeout} s: wheels stopped')
            self._publish(ref)

    def stand_still(self) -> None:
        self._publish(self.front.halt(self._now()))

    def _publish(self, ref: WheelReference) -> None:
        msg = JointState(name=self.joints, velocity=[ref.left, ref.right])
        msg.header.stamp = self.clock_.stamp(ref.k)
        self.pub_ref.publish(msg)
        self.counters.tick(ref.k)


main = node_main(CmdVelBridgeNode)


if __name__ == '__main__':
    raise SystemExit(main())
