"""diff_drive_sim: the simulated robot (dr_ugv_sim.diff_drive) behind ROS topics.

Every fast period t_k = k T it publishes the state at t_k, the gate's inputs first (the critical path):
``/wheel_encoders`` (the *measured* wheel speeds and angles, for the sensor gate: with the output
disturbance d(t_k) of ``disturbance.*``, which by default also moves the wheels, see dr_ugv_sim.diff_drive),
``/odom`` and ``/tf`` odom -> base_link (ground truth), ``/joint_states`` (true angle,
speed, applied voltage in effort) and ``/wheel_currents`` (mean armature current of the last period in
effort); then ``/clock`` = t_k (lockstep only; last, as no node's output depends on when its clock moves).
All stamped t_k; no wall-clock time enters a message.

Commands: ``left/voltage_cmd`` and ``right/voltage_cmd`` (dr_ugv_msgs/WheelCommand, ``voltage`` = u, V),
stamped with the period they were computed for.

* lockstep (default): before t_0 the node waits (a steady-clock poll, outside the simulation) until both
  command topics have a publisher, ``/wheel_encoders`` and ``/odom`` each have ``wait_for_subscribers``
  subscriptions and the nodes ``wait_for_nodes`` are discovered, for 0.2 s in a row (with ``only_nodes``
  it exits 75 when a node of another graph is seen on the domain, before t_0 or later); then it publishes
  period 0 and integrates [t_k, t_k+1) as soon as both commands stamped t_k are in, then publishes
  period k+1. A NaN/inf command counts and applies 0 V for that period.
  With ``recorder_window`` W > 0 it also waits, before publishing period k, until the recorder's
  ``/recorder/progress`` says it holds every message of period k - W: the graph never outruns the recorder
  by more than W periods, fewer than any writer's history depth, so nothing is lost whatever the load.
* real time (``lockstep: false``): a timer on the node clock (wall, or /clock from elsewhere with
  use_sim_time) steps every period with the newest commands held (ZOH); a command older than
  ``command_timeout`` is replaced by 0 V (0 disables). Periods the timer missed are stepped too.

In lockstep the node publishes /clock and sets its own ``use_sim_time`` false (it never reads its clock
there). ``duration`` > 0 stops the simulation after t = duration (the node keeps running, idle). At
shutdown the node logs the lockstep speed (simulated s per wall s).
"""
from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState, TimeReference
from tf2_msgs.msg import TFMessage

from dr_ugv_base.limits import DURATION_S, PERIOD_S, PHYSICAL
from dr_ugv_msgs.msg import WheelCommand
from dr_ugv_ros.convert import yaw_to_quaternion
from dr_ugv_ros.diagnostics import Counters
from dr_ugv_ros.endpoints import publisher, subscription
from dr_ugv_ros.inputs import PeriodInputs
from dr_ugv_ros.interfaces import DEPTH, PROGRESS, WHEELS
from dr_ugv_ros.node import RetryElsewhere, follow_no_clock, node_main
from dr_ugv_ros.params import Params
from dr_ugv_ros.periods import PeriodClock
from dr_ugv_sim.diff_drive import DiffDriveParams, DiffDriveSim, OutputDisturbance, held_command
from dr_ugv_sim.kinematics import DiffDriveGeometry, Pose2D
from dr_ugv_sim.servo import ServoParams

__all__ = ['DiffDriveSimNode', 'main']

SETTLE_POLLS = 10     # x 20 ms
ALONE_CHECK_S = 0.25  # s of wall time between checks for another graph on the domain, once running


class DiffDriveSimNode(Node):
    """The diff_drive_sim node (see the module doc)."""

    def __init__(self, **kwargs):
        super().__init__('diff_drive_sim', **kwargs)
        p = Params(self)
        T = p.double('period', 0.1, 'fast period T, s', *PERIOD_S)
        self.lockstep = p.boolean('lockstep', True, 'step when both commands of the period are in (true) '
                                                     'or on a timer with held commands (false)')
        if self.lockstep:
            follow_no_clock(self, 'in lockstep this node is the clock (it publishes /clock)')
        self.wait_subs = p.integer('wait_for_subscribers', 1, 'lockstep: subscriptions /odom and '
                                   '/wheel_encoders must each have before t_0', 0, 100)
        self.wait_nodes = p.strings('wait_for_nodes', 'lockstep: nodes to discover before t_0')
        self.only_nodes = Counter(p.strings(
            'only_nodes', 'lockstep: the names of every node of the graph (empty: not checked); any other '
            'node, or one of these twice, on the domain is another graph there: it exits 75'))
        self.window = p.integer('recorder_window', 0, 'lockstep: publish period k only once the recorder '
                                'holds every message of period k - window (its /recorder/progress); 0: no '
                                'recorder in the loop', 0, DEPTH // 2)
        self.duration = p.double('duration', 0.0, 'stop after this simulated time, s (0: never)', *DURATION_S)
        timeout = p.double('command_timeout', 0.5, 'real time: a command older than this (s) gives 0 V '
                                                   '(0 disables)', 0.0, 3600.0)
        params = self._robot(p, T, timeout)
        self.odom_frame = p.string('odom_frame_id', 'odom', 'fixed frame (REP-105)')
        self.base_frame = p.string('base_frame_id', 'base_link', 'robot frame (REP-105)')
        # The pose is exact (ground truth): a tiny variance rather than zeros, which many consumers read as
        # "unknown" (diff_drive_controller's parameters: x, y, z, roll, pitch, yaw)
        self.covariance = {}
        for kind in ('pose', 'twist'):
            name = f'{kind}_covariance_diagonal'
            variances = p.doubles(name, [1e-9] * 6, f'/odom {kind} variances (x, y, z, roll, pitch, yaw: m², '
                                  'rad², per s²): ground truth, exact up to rounding')
            if len(variances) != 6 or min(variances) < 0:
                raise p.error(name, f'must be 6 variances >= 0, got {variances}')
            self.covariance[kind] = np.diag(variances).ravel()
        self.joints = [p.string(f'{w}.joint', f'{w}_wheel_joint', 'joint name') for w in WHEELS]
        diag = p.double('diagnostics_period', 1.0, 'counters on /diagnostics every this many s of stamps',
                        0.0, 3600.0)
        self.sim = DiffDriveSim(params)
        self.timeout = timeout
        self.clock_ = PeriodClock(T)
        self.k0 = 0                        # absolute period index of the simulator's k = 0
        self.K = round(self.duration / T) if self.duration > 0 else None
        self.latest: dict[str, tuple[float, int | None]] = {w: (0.0, None) for w in WHEELS}
        self._endpoints(diag)
        self.started = False
        self.ready_polls = 0
        self.wall: list[float] = []
        if self.lockstep:
            self.poll = self.create_timer(0.02, self.try_start, clock=Clock(clock_type=ClockType.STEADY_TIME))
        else:
            self.create_timer(T, self.on_timer)
        self.get_logger().info(f"{'lockstep' if self.lockstep else 'real-time'} simulation, T = {T} s")

    @staticmethod
    def _robot(p: Params, T: float, timeout: float) -> DiffDriveParams:
        """The simulated robot from the parameters: the servos, the geometry, the disturbance, the start."""
        servos = {}
        for w in WHEELS:
            back_emf = p.double(f'{w}.back_emf', 0.0, 'back-EMF constant k_e, V s/rad (0: 1/gain, the '
                                                      'loss-free motor)', *PHYSICAL)
            servos[w] = p.dataclass(ServoParams, f'{w}.', back_emf=back_emf or None)
        geometry = p.dataclass(DiffDriveGeometry)
        disturbance = p.dataclass(OutputDisturbance, 'disturbance.')
        with p.core("'initial_pose.*'"):
            pose = Pose2D(p.double('initial_pose.x', 0.0, 'initial x in odom, m'),
                          p.double('initial_pose.y', 0.0, 'initial y in odom, m'),
                          p.double('initial_pose.yaw', math.pi / 2, 'initial yaw in odom, rad (pi/2: +y, the '
                                                                    'start of the H path)'))
            return DiffDriveParams(period=T, left=servos['left'], right=servos['right'], geometry=geometry,
                                   initial_pose=pose, disturbance=disturbance, command_timeout=timeout)

    def _endpoints(self, diagnostics_period: float) -> None:
        """The counters, the command buffers, the publishers and the subscriptions."""
        self.counters = Counters(self, self.clock_, diagnostics_period, [
            'periods', 'rejected_nonfinite', 'rejected_out_of_order', 'rejected_off_grid', 'repeated',
            'stale_commands'])
        # the commands of each wheel, by period: in lockstep from period k0 on (see on_timer for real time)
        self.cmds = {w: PeriodInputs(('u',), start=self.k0, count=self.counters.inc) for w in WHEELS}
        self.pub_clock = publisher(self, '/clock', ClockMsg) if self.lockstep else None
        self.pub_enc = publisher(self, '/wheel_encoders', JointState)
        self.pub_odom = publisher(self, '/odom', Odometry)
        self.pub_tf = publisher(self, '/tf', TFMessage)
        self.pub_joints = publisher(self, '/joint_states', JointState)
        self.pub_currents = publisher(self, '/wheel_currents', JointState)
        for w in WHEELS:
            subscription(self, f'/{w}/voltage_cmd', WheelCommand, lambda m, w=w: self.on_command(w, m))
        self.recorded = -1          # the recorder holds every message of the periods up to this one
        if self.lockstep and self.window:
            subscription(self, PROGRESS, TimeReference, self.on_progress)

    # -- lockstep ----------------------------------------------------------------------------------
    def try_start(self) -> None:
        ready = all(self.count_publishers(self.resolve_topic_name(f'{w}/voltage_cmd')) for w in WHEELS) and \
            all(pub.get_subscription_count() >= self.wait_subs for pub in (self.pub_enc, self.pub_odom)) and \
            set(self.wait_nodes) <= set(self.get_node_names())
        self.check_alone('before t_0')
        # ready on SETTLE_POLLS polls in a row: endpoints match a little after their nodes are seen
        self.ready_polls = self.ready_polls + 1 if ready else 0
        if self.ready_polls >= SETTLE_POLLS and not self.started:
            self.poll.cancel()
            if self.only_nodes:     # discovery may show another graph later: checked as the run goes on
                self.create_timer(ALONE_CHECK_S, lambda: self.check_alone('during the run'),
                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.started = True
            self.wall.append(time.perf_counter())
            self.publish_state()

    def check_alone(self, when: str) -> None:
        """With ``only_nodes``: RetryElsewhere (exit 75) while a node of another graph is on the domain."""
        if self.only_nodes and (foreign := Counter(self.get_node_names()) - self.only_nodes):
            raise RetryElsewhere(f'another graph shares DDS domain {self.context.get_domain_id()} {when}: '
                                 f'its node(s) {", ".join(sorted(foreign))} (this graph has '
                                 f'{", ".join(sorted(self.only_nodes))})')

    def on_command(self, wheel: str, msg: WheelCommand) -> None:
        given = msg.voltage
        u = given if math.isfinite(given) else 0.0      # a NaN/inf command applies 0 V
        k = self.clock_.index(msg.header.stamp)
        if self.cmds[wheel].offer('u', k, u) != 'new':
            return
        self.counters.inc('rejected_nonfinite', not math.isfinite(given))
        if self.lockstep:
            self.try_step()
        else:   # the newest command is held (ZOH) until the timer steps
            self.cmds[wheel].take_latest()
            self.latest[wheel] = (u, k)

    def on_progress(self, msg: TimeReference) -> None:
        k = self.clock_.index(msg.time_ref)
        if k is not None and k > self.recorded:
            self.recorded = k
            self.try_step()

    def try_step(self) -> None:
        while self.started and self._running():
            k = self.k0 + self.sim.k
            if not all(k in self.cmds[w].buffers['u'] for w in WHEELS):
                return
            if self.window and self.lockstep and self.recorded < k + 1 - self.window:
                return      # the recorder is a window behind: it is waited for, never outrun
            u = [self.cmds[w].take()[1]['u'] for w in WHEELS]
            self.sim.step(*u)
            self.publish_state()

    def _running(self) -> bool:
        return self.K is None or self.sim.k < self.K

    # -- real time ---------------------------------------------------------------------------------
    def on_timer(self) -> None:
        k_now = self.clock_.floor_index(self.get_clock().now().nanoseconds)
        if not self.started:
            self.started = True
            self.k0 = k_now
            self.wall.append(time.perf_counter())
            self.publish_state()
            return
        while self._running() and self.k0 + self.sim.k < k_now:
            t = self.clock_.seconds(self.k0 + self.sim.k)
            u = []
            for w in WHEELS:
                value, k_cmd = self.latest[w]
                t_cmd = None if k_cmd is None else self.clock_.seconds(k_cmd)
                self.counters.inc('stale_commands', held_command(1.0, t_cmd, t, self.timeout) == 0.0)
                u.append(held_command(value, t_cmd, t, self.timeout))
            self.sim.step(*u)
            self.publish_state()

    # -- output ------------------------------------------------------------------------------------
    def publish_state(self) -> None:
        st = self.sim.state()
        k = self.k0 + st.k
        stamp = self.clock_.stamp(k)
        wheels = (st.left, st.right)
        enc = JointState(name=self.joints, position=[w.angle for w in wheels],
                         velocity=[w.measured_speed for w in wheels])
        enc.header.stamp = stamp
        self.pub_enc.publish(enc)
        odom = Odometry(child_frame_id=self.base_frame)
        odom.header.stamp = stamp
        odom.header.frame_id = self.odom_frame
        qx, qy, qz, qw = yaw_to_quaternion(st.pose.yaw)
        pose = odom.pose.pose
        pose.position.x, pose.position.y = st.pose.x, st.pose.y
        pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = qx, qy, qz, qw
        v, omega = self.sim.params.geometry.twist(st.left.speed, st.right.speed)
        odom.twist.twist.linear.x, odom.twist.twist.angular.z = v, omega
        odom.pose.covariance, odom.twist.covariance = self.covariance['pose'], self.covariance['twist']
        self.pub_odom.publish(odom)
        tf = TransformStamped(child_frame_id=self.base_frame)
        tf.header = odom.header
        tf.transform.translation.x, tf.transform.translation.y = st.pose.x, st.pose.y
        tf.transform.rotation = pose.orientation
        self.pub_tf.publish(TFMessage(transforms=[tf]))
        joints = JointState(name=self.joints, position=[w.angle for w in wheels],
                            velocity=[w.speed for w in wheels], effort=[w.voltage for w in wheels])
        joints.header.stamp = stamp
        self.pub_joints.publish(joints)
        currents = JointState(name=self.joints, effort=[w.current for w in wheels])
        currents.header.stamp = stamp
        self.pub_currents.publish(currents)
        if self.pub_clock is not None:
            self.pub_clock.publish(ClockMsg(clock=stamp))
        self.counters.inc('periods')
        self.counters.tick(k, lambda: self._wheel_figures(st), force=not self._running())
        if not self._running():
            self.wall.append(time.perf_counter())
            self.get_logger().info(f'finished at t = {st.t:.3f} s')

    def _wheel_figures(self, st) -> dict[str, float]:
        out = {}
        for w, ws in zip(WHEELS, (st.left, st.right), strict=True):
            out[f'{w}.time_saturated_s'] = ws.time_saturated
            out[f'{w}.time_dead_zone_s'] = ws.time_dead_zone
            out[f'{w}.energy_J'] = ws.energy
        return out

    def on_teardown(self) -> None:
        if len(self.wall) >= 1 and self.sim.k:
            end = self.wall[1] if len(self.wall) > 1 else time.perf_counter()
            sim_s = self.sim.k * self.sim.params.period
            wall = max(end - self.wall[0], 1e-9)
            self.get_logger().info(f'{self.sim.k} periods, {sim_s:.2f} s simulated in {wall:.2f} s wall: '
                                   f'{sim_s / wall:.1f}x real time')


main = node_main(DiffDriveSimNode)


if __name__ == '__main__':
    raise SystemExit(main())
