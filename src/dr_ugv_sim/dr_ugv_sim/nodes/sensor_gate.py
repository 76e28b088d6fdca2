"""sensor_gate: the slow position sensor (dr_ugv_sim.gate) between the robot state and the controllers.

For every period k it takes the state stamped t_k, ``/odom`` (pose) and ``/wheel_encoders`` (measured
wheel speeds), and asks the core gate whether sample k passes (every N-th period, seeded random losses
or bursts). A passed sample goes out on ``/sensor/pose`` (geometry_msgs/PoseStamped) and
``/sensor/wheel_speeds`` (sensor_msgs/JointState, velocity), stamped t_k, the time it was sampled. Then,
always, ``/sensor/schedule`` (sensor_msgs/TimeReference, source ``sample`` or ``none``) and
``/sensor/energy`` (dr_ugv_msgs/SensorEnergy stamped t_k, cumulative: samples (taken), lost, triggered
(taken + lost: the sensor fired), energy, J).

A state with a NaN/inf value is rejected by the core and counted; its period still gets a schedule
(``none``) so that the controllers can go on. If period k is incomplete and the missing input's topic
has already delivered a later period (each topic arrives in order, so the missing message was lost: real
time only), k is closed as ``none`` (counted ``incomplete``).

The gate reads no clock, so it sets its ``use_sim_time`` false (it would only wake it on every /clock).
"""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState, TimeReference

from dr_ugv_msgs.msg import SensorEnergy
from dr_ugv_ros.diagnostics import Counters
from dr_ugv_ros.endpoints import publisher, subscription
from dr_ugv_ros.inputs import PeriodInputs
from dr_ugv_ros.node import follow_no_clock, node_main
from dr_ugv_ros.params import Params
from dr_ugv_ros.periods import PeriodClock
from dr_ugv_sim.gate import GateParams, SensorGate

__all__ = ['SensorGateNode', 'main']


class SensorGateNode(Node):
    """The sensor_gate node (see the module doc)."""

    def __init__(self, **kwargs):
        super().__init__('sensor_gate', **kwargs)
        follow_no_clock(self, 'the gate reads no clock: its time is the stamps of /odom and /wheel_encoders')
        p = Params(self)
        self.params = p.dataclass(GateParams)
        self.joints = [p.string(f'{w}.joint', f'{w}_wheel_joint', 'joint name') for w in ('left', 'right')]
        diag = p.double('diagnostics_period', 1.0, 'counters on /diagnostics every this many s of stamps',
                        0.0, 3600.0)
        self.gate = SensorGate(self.params)
        self.clock_ = PeriodClock(self.params.period)
        self.counters = Counters(self, self.clock_, diag, [
            'periods', 'incomplete', 'rejected_off_grid', 'rejected_out_of_order', 'repeated'])
        self.inputs = PeriodInputs(('odom', 'enc'), count=self.counters.inc)
        self.pub_pose = publisher(self, '/sensor/pose', PoseStamped)
        self.pub_speeds = publisher(self, '/sensor/wheel_speeds', JointState)
        self.pub_schedule = publisher(self, '/sensor/schedule', TimeReference)
        self.pub_energy = publisher(self, '/sensor/energy', SensorEnergy)
        subscription(self, '/odom', Odometry, lambda m: self.on_input('odom', m))
        subscription(self, '/wheel_encoders', JointState, lambda m: self.on_input('enc', m))
        g = self.params
        self.get_logger().info(f'gate: T = {g.period} s, N = {g.N}, pattern {g.kind}')

    def on_input(self, topic: str, msg) -> None:
        if self.inputs.offer(topic, self.clock_.index(msg.header.stamp), msg) != 'new':
            return
        while (period := self.inputs.take()) is not None:
            k, have, complete = period
            if complete:
                self.period(k, have['odom'], have['enc'])
            else:   # one input was lost (real time only): the period has no sample
                self.counters.inc('incomplete')
                self.period(k, None, None)

    def _speeds(self, enc: JointState) -> list[float]:
        try:
            return [float(enc.velocity[enc.name.index(j)]) for j in self.joints]
        except (ValueError, IndexError):
            return [float('nan')] * len(self.joints)

    def period(self, k: int, odom: Odometry | None, enc: JointState | None) -> None:
        stamp = self.clock_.stamp(k)
        passed = False
        if odom is not None:
            pose = odom.pose.pose
            speeds = self._speeds(enc)
            q = pose.orientation
            values = (pose.position.x, pose.position.y, pose.position.z, q.x, q.y, q.z, q.w, *speeds)
            passed = self.gate.offer(self.clock_.seconds(k), values).passed
        if passed:
            out = PoseStamped(pose=pose)
            out.header.stamp = stamp
            out.header.frame_id = odom.header.frame_id
            self.pub_pose.publish(out)
            ws = JointState(name=self.joints, velocity=speeds)
            ws.header.stamp = stamp
            self.pub_speeds.publish(ws)
        sched = TimeReference(time_ref=stamp, source='sample' if passed else 'none')
        sched.header.stamp = stamp
        self.pub_schedule.publish(sched)
        g = self.gate
        energy = SensorEnergy(samples=g.taken, lost=g.lost, triggered=g.triggered, energy=float(g.energy))
        energy.header.stamp = stamp
        self.pub_energy.publish(energy)
        self.counters.inc('periods')
        self.counters.tick(k, lambda: {'taken': g.taken, 'skipped': g.skipped, 'lost': g.lost,
                                       'rejected_nonfinite': g.rejected_nonfinite, 'energy_J': g.energy})


main = node_main(SensorGateNode)


if __name__ == '__main__':
    raise SystemExit(main())
