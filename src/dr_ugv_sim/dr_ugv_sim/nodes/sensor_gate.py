"""sensor_gate: the slow position sensor (dr_ugv_sim.gate) between the robot state and the controllers.

``source: sim`` (the simulation graph). For every period k it takes the state stamped t_k, ``/odom`` (pose)
and ``/wheel_encoders`` (measured wheel speeds), and asks the core gate whether sample k passes (every N-th
period, seeded random losses or bursts). If period k is incomplete and the missing input's topic has
already delivered a later period (each topic arrives in order, so the missing message was lost: real time
only), k is closed as ``none`` (counted ``incomplete``).

``source: robot`` (no simulator). The node's clock paces the periods: right after each t_k = k T (its timer
is aligned to the grid once, at start) it closes period k. Its slot is (t_k - T, t_k]: on a sample period
the newest pose of the position source (``pose_topic``, ``pose_type`` PoseStamped or Odometry) and the
newest ``/joint_states`` (the mean velocity of the joints ``left_wheel_names`` / ``right_wheel_names``, as
diff_drive_controller) stamped inside the slot are the sample; a slot without both is a lost sample, counted
``no_measurement`` (the sensor fired, nothing came). A period closed more than ``max_lateness`` after its
t_k (the machine was busy) has no sample (``late``; one the clock skipped entirely, ``missed_deadlines``),
never an older one; the lateness of each period (p50, p99, max over the diagnostics window, ms) goes to
``/diagnostics``. One period ahead it says on ``/sensor/slots`` (TimeReference stamped with the slot's end,
``sample`` or ``none``) whether the next slot is a sample slot, so that a driver can power the sensor only
for the slots it needs.

Both: a passed sample goes out on ``/sensor/pose`` (geometry_msgs/PoseStamped) and ``/sensor/wheel_speeds``
(sensor_msgs/JointState, velocity, joints ``left.joint`` / ``right.joint``), stamped t_k. Then, always,
``/sensor/schedule`` (sensor_msgs/TimeReference, ``sample`` or ``none``) and ``/sensor/energy``
(dr_ugv_msgs/SensorEnergy stamped t_k, cumulative: samples (taken), lost, triggered (taken + lost: the sensor
fired), energy, J). A state with a NaN/inf value is rejected by the core and counted; its period still gets
a schedule (``none``) so that the controllers can go on.

In the simulation graph the gate reads no clock, so it sets its ``use_sim_time`` false (it would only wake
it on every /clock); on a robot it reads the node clock.

A managed node (dr_ugv_ros.lifecycle): deactivated on a robot, it says on /sensor/slots that the next slot
needs no sensor; activated again, it joins the grid afresh.
"""
from __future__ import annotations

import time
from collections import deque

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState, TimeReference

from dr_ugv_msgs.msg import SensorEnergy
from dr_ugv_ros.diagnostics import Counters
from dr_ugv_ros.endpoints import publisher, subscription
from dr_ugv_ros.inputs import PeriodInputs
from dr_ugv_ros.interfaces import WHEELS
from dr_ugv_ros.lifecycle import ManagedNode
from dr_ugv_ros.node import follow_no_clock, node_main
from dr_ugv_ros.params import Params
from dr_ugv_ros.periods import PeriodClock, stamp_ns
from dr_ugv_sim.gate import GateParams, SensorGate

__all__ = ['SensorGateNode', 'main']

POSE_TYPES = {'PoseStamped': PoseStamped, 'Odometry': Odometry}
KEPT = 64           # robot source: the newest messages of each input kept (several slots of a fast source)


class SensorGateNode(ManagedNode):
    """The sensor_gate node (see the module doc)."""

    def __init__(self, **kwargs):
        super().__init__('sensor_gate', **kwargs)

    def configure(self, p: Params) -> None:
        self.robot = p.string('source', 'sim', "sim: the simulator's /odom and /wheel_encoders, stamped t_k; "
                              'robot: a pose source and /joint_states, sampled on the N T grid by the node '
                              'clock', ('sim', 'robot')) == 'robot'
        if not self.robot:
            follow_no_clock(self, 'the gate reads no clock: its time is the stamps of /odom and '
                                  '/wheel_encoders')
        self.params = p.dataclass(GateParams)
        self.joints = [p.string(f'{w}.joint', f'{w}_wheel_joint', 'joint name') for w in WHEELS]
        diag = p.double('diagnostics_period', 1.0, 'counters on /diagnostics every this many s of stamps',
                        0.0, 3600.0)
        self.gate = SensorGate(self.params)
        self.clock_ = PeriodClock(self.params.period)
        self.counters = Counters(self, self.clock_, diag, [
            'periods', 'incomplete', 'rejected_off_grid', 'rejected_out_of_order', 'repeated',
            'no_measurement', 'late', 'missed_deadlines', 'missing_joints'])
        self.pub_pose = publisher(self, '/sensor/pose', PoseStamped)
        self.pub_speeds = publisher(self, '/sensor/wheel_speeds', JointState)
        self.pub_schedule = publisher(self, '/sensor/schedule', TimeReference)
        self.pub_energy = publisher(self, '/sensor/energy', SensorEnergy)
        self.pub_slots = publisher(self, '/sensor/slots', TimeReference)     # offered always, used on a robot
        if self.robot:
            self._robot_source(p)
        else:
            self.inputs = PeriodInputs(('odom', 'enc'), count=self.counters.inc)
            subscription(self, '/odom', Odometry, lambda m: self.on_input('odom', m))
            subscription(self, '/wheel_encoders', JointState, lambda m: self.on_input('enc', m))
        g = self.params
        self.get_logger().info(f'gate: T = {g.period} s, N = {g.N}, pattern {g.kind}'
                               f'{f", robot: {self.pose_topic} and /joint_states" if self.robot else ""}')

    def on_active(self) -> None:
        """Robot source: the grid is joined afresh (a period while inactive is neither missed nor late)."""
        if self.robot:
            self.last_k = None

    def stand_still(self) -> None:
        """Robot source: the next slot needs no sensor (a driver may power it down)."""
        if self.robot and self.last_k is not None:
            self._announce(self.last_k + 1, False)

    # -- sim source: the state stamped t_k ---------------------------------------------------------
    def on_input(self, topic: str, msg) -> None:
        if self.inputs.offer(topic, self.clock_.index(msg.header.stamp), msg) != 'new':
            return
        while (period := self.inputs.take()) is not None:
            k, have, complete = period
            if not complete:   # one input was lost (real time only): the period has no sample
                self.counters.inc('incomplete')
                self.period(k)
                continue
            odom, enc = have['odom'], have['enc']
            try:
                speeds = [float(enc.velocity[enc.name.index(j)]) for j in self.joints]
            except (ValueError, IndexError):
                speeds = [float('nan')] * len(self.joints)
            self.period(k, odom.pose.pose, speeds, odom.header.frame_id)

    # -- robot source: a pose source and /joint_states on the node clock's grid ----------------------
    def _robot_source(self, p: Params) -> None:
        T = self.params.period
        self.pose_topic = p.string('pose_topic', 'pose', 'the position source (a motion capture, UWB, a '
                                   'camera)')
        kind = p.string('pose_type', 'PoseStamped', 'its message type', tuple(POSE_TYPES))
        self.sides = [p.strings(f'{w}_wheel_names', f'the {w} wheels\' joints in /joint_states (their mean)')
                      or [self.joints[j]] for j, w in enumerate(WHEELS)]
        self.max_lateness = p.double('max_lateness', T / 2, 'a period closed later than this after its t_k '
                                     'has no sample, s', 0.0, 10.0)
        self.poses: deque = deque(maxlen=KEPT)        # (stamp ns, pose, frame)
        self.states: deque = deque(maxlen=KEPT)       # (stamp ns, [left, right] speeds)
        self.lateness: list[float] = []
        self.last_k: int | None = None
        # a source outside the stack, at its own rate: sensor-data QoS matches reliable and best-effort ones
        self.create_subscription(POSE_TYPES[kind], self.pose_topic, self.on_pose, qos_profile_sensor_data)
        subscription(self, '/joint_states', JointState, self.on_joints)
        self.timer = self.create_timer(T, self.on_tick)

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def on_pose(self, msg) -> None:
        pose = msg.pose.pose if isinstance(msg, Odometry) else msg.pose
        self.poses.append((stamp_ns(msg.header.stamp), pose, msg.header.frame_id))

    def on_joints(self, msg: JointState) -> None:
        try:
            speeds = [float(np.mean([msg.velocity[msg.name.index(n)] for n in names]))
                      for names in self.sides]
        except (ValueError, IndexError):       # not the wheels' joint states
            self.counters.inc('missing_joints')
            return
        self.states.append((stamp_ns(msg.header.stamp), speeds))

    def on_tick(self) -> None:
        now = self._now_ns()
        k = self.clock_.floor_index(now)
        if self.last_k is None:
            # align the timer to the grid once, at the first tick: the ticks then come right after each t_k
            phase = now - k * self.clock_.period_ns
            if phase > 1_000_000:
                time.sleep((self.clock_.period_ns - phase) / 1e9)
                self.timer.reset()
                now = self._now_ns()
                k = self.clock_.floor_index(now)
            self.last_k = k - 1
        for j in range(self.last_k + 1, k + 1):
            late = (now - j * self.clock_.period_ns) / 1e9
            if self.counters.every:         # the window the diagnostics empty (none: nothing kept)
                self.lateness.append(late)
            if j < k:
                self.counters.inc('missed_deadlines')
            self._robot_period(j, late)
        self.last_k = k
        self._announce(k + 1, self.gate.scheduled(self.clock_.seconds(k + 1)))

    def _announce(self, k: int, sample: bool) -> None:
        """On /sensor/slots: whether slot k needs the sensor."""
        nxt = TimeReference(time_ref=self.clock_.stamp(k), source='sample' if sample else 'none')
        nxt.header.stamp = nxt.time_ref
        self.pub_slots.publish(nxt)

    def _robot_period(self, k: int, late: float) -> None:
        end = k * self.clock_.period_ns
        start = end - self.clock_.period_ns
        if late > self.max_lateness:
            self.counters.inc('late')
            self.period(k, missed=True)
            return
        pose = next((x for x in reversed(self.poses) if start < x[0] <= end), None)
        state = next((x for x in reversed(self.states) if start < x[0] <= end), None)
        if pose is None or state is None:
            if self.gate.scheduled(self.clock_.seconds(k)):
                self.counters.inc('no_measurement')
            self.period(k, missed=True)
            return
        self.period(k, pose[1], state[1], pose[2])

    def _lateness(self) -> dict[str, float]:
        """The lateness of the periods since the last diagnostics (ms), and a fresh window."""
        late, self.lateness = np.array(self.lateness) * 1e3, []
        if not len(late):
            return {}
        return {'lateness_p50_ms': float(np.percentile(late, 50)), 'lateness_p99_ms': float(np.percentile(
            late, 99)), 'lateness_max_ms': float(late.max())}

    # -- both ---------------------------------------------------------------------------------------
    def period(self, k: int, pose=None, speeds: list[float] | None = None, frame: str = '',
               missed: bool = False) -> None:
        """Close period k with the state (pose, wheel speeds), or without one: ``missed``, the robot's sensor
        gave none (a scheduled sample is lost); else a lost message (the core gate is not asked)."""
        stamp = self.clock_.stamp(k)
        t = self.clock_.seconds(k)
        if pose is None:
            passed = missed and self.gate.miss(t).passed
        else:
            q = pose.orientation
            values = (pose.position.x, pose.position.y, pose.position.z, q.x, q.y, q.z, q.w, *speeds)
            passed = self.gate.offer(t, values).passed
        if passed:
            out = PoseStamped(pose=pose)
            out.header.stamp = stamp
            out.header.frame_id = frame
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
                                       'rejected_nonfinite': g.rejected_nonfinite, 'energy_J': g.energy,
                                       **(self._lateness() if self.robot else {})})


main = node_main(SensorGateNode)


if __name__ == '__main__':
    raise SystemExit(main())
