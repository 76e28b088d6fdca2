"""wheel_controller: one wheel's speed loop (fast PI, IC or MBDR of the core) every fast period T.

Inputs, all stamped t_k = k T and buffered by k (docs/architecture.md, lockstep protocol step 4):

* ``/sensor/schedule`` (sensor_msgs/TimeReference): ``sample`` or ``none`` for period k;
* ``/sensor/wheel_speeds`` (sensor_msgs/JointState): the gated measured wheel speed (velocity, rad/s) of
  joint ``<wheel>_wheel_joint``, on the periods the schedule says ``sample``;
* ``/wheel_speed_ref`` (sensor_msgs/JointState): the wheel-speed reference (velocity, rad/s). With
  ``reference_mode: sampled`` (the stack's planner) it comes on every position sample, i.e. on the same
  periods, and a period waits for it; held in between. With ``reference_mode: latest`` (any other source,
  e.g. cmd_vel_bridge) a period uses the newest reference stamped at or before t_k and waits for none.

Period k is computed exactly once, in order, when its schedule is there and, for a ``sample`` period,
the sample and the reference stamped t_k too (dr_ugv_ros.inputs.PeriodInputs). A period whose missing
input was lost (real time only) is computed with what it has (a missing sample is a lost sample, a missing
reference is held), counted ``incomplete``. The core's LoopSupervisor runs the strategy; the node only
translates messages.

On a robot, ``command_topic`` (``{wheel}`` is this controller's wheel) names a ros2_control
forward_command_controller's ``~/commands``: each u(k) goes there too, as std_msgs/Float64MultiArray
``[command_scale * u]`` (1: the effort interface in volts; 1/battery: a duty cycle), with that controller's
QoS (``rclcpp::SystemDefaultsQoS``, forward_command_controller/src/forward_controllers_base.cpp).

The topic that moves the wheel (that one on a robot, else ``<wheel>/voltage_cmd``) must have a subscriber:
until it has, a period is held, not computed, as if its actuator were one more input (its integrators would
wind up against a wheel that gets no command). In real time the next period's inputs close a held period:
0 V, the loop not stepped, counted ``actuator_unmatched``; in lockstep nothing else comes, and the period
is computed once the actuator is there (a steady-clock poll), exactly as it would have been.

Outputs: ``<wheel>/voltage_cmd`` (dr_ugv_msgs/WheelCommand: u(k), V) and ``<wheel>/controller_state``
(dr_ugv_msgs/ControllerState: r, y (NaN when no sample), u, running and the strategy's own signals, NaN
where it has none: the output used and the error (fast, IC), the model output (IC), the slow controller's
output v (MBDR)), both stamped t_k, framed in the wheel's joint.

Safe behaviour: a NaN/inf sample or reference is rejected and counted, the sample is treated as lost and
the reference held. When the newest valid sample is older than ``max_sample_age`` the loop stops (0 V)
and restarts on the next slow-grid period with a fresh sample (dr_ugv_control.supervisor, also run by the
offline run). The sample age is counted in stamps; the node reads no clock, so it sets its
``use_sim_time`` false (it would only wake it on every /clock).

A managed node (dr_ugv_ros.lifecycle): configure builds the loop, deactivate sends 0 V (on both command
topics) and stops, a reactivated loop starts afresh at its next sample; stopped by a signal while active,
it leaves the forward controller a last 0 (which that controller would otherwise hold).

The loop: either a controllers file (``controllers_file``, written by ``dr-ugv design --controllers-out``
or by the scenario runner: the discrete controllers as coefficients, run on numpy alone), or the plant,
model and PID parameters, from which the node synthesises them with python-control at start-up.
"""
from __future__ import annotations

import math

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.qos import qos_profile_system_default
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import Float64MultiArray, Header

from dr_ugv_base.limits import KP, ND, PERIOD_S, RATIO_N, TD_S, TI_S
from dr_ugv_control.controllers import Controllers, ControllersFileError, load_controllers
from dr_ugv_control.loopfile import DEFAULT_ND, LoopFileError
from dr_ugv_control.strategies import STRATEGIES, make_strategy
from dr_ugv_control.supervisor import LOST_IN_A_ROW, LoopSupervisor, default_max_age
from dr_ugv_control.ugv import EQ12
from dr_ugv_msgs.msg import ControllerState, WheelCommand
from dr_ugv_ros.diagnostics import Counters
from dr_ugv_ros.endpoints import publisher, subscription
from dr_ugv_ros.inputs import PeriodInputs
from dr_ugv_ros.interfaces import WHEELS
from dr_ugv_ros.lifecycle import ManagedNode
from dr_ugv_ros.node import follow_no_clock, node_main
from dr_ugv_ros.params import ConfigError, Params
from dr_ugv_ros.periods import PeriodClock

__all__ = ['WheelControllerNode', 'main']

ACTUATOR_POLL_S = 0.02      # how often a held period looks for its actuator (steady clock)

# loop-file keys -> the parameters that carry them
_KEY_TO_PARAM = {'T': 'period', 'N': 'N', 'controller': 'pid'}


def _parameter(key: str) -> str:
    """The parameter that carries loop-file key ``key`` (``controller.Kp`` -> ``pid.Kp``)."""
    head, _, tail = key.partition('.')
    return _KEY_TO_PARAM.get(head, head) + ('.' + tail if tail else '')


# ControllerState's strategy signals, NaN but where the strategy sets one (strategies.Strategy.signals)
NO_SIGNALS = dict.fromkeys(('output_used', 'model_output', 'error', 'slow_output'), math.nan)

class WheelControllerNode(ManagedNode):
    """The wheel_controller node (see the module doc)."""

    def __init__(self, **kwargs):
        super().__init__('wheel_controller', **kwargs)

    def configure(self, p: Params) -> None:
        follow_no_clock(self, 'the controller reads no clock: its time is the stamps of its inputs')
        # the wheel its name says (right_wheel_controller: right), as the installed files name no node
        named = next((w for w in WHEELS if self.get_name().startswith(f'{w}_')), 'left')
        wheel = p.string('wheel', named, 'which wheel this controller drives (default: the one its node name '
                         'begins with, else left)', WHEELS)
        self.joint = p.string('joint', f'{wheel}_wheel_joint', 'the wheel in JointState messages')
        strategy = p.string('strategy', 'mbdr', 'control strategy of the core (dr_ugv_control.strategies)',
                            STRATEGIES)
        T = p.double('period', 0.1, 'fast (control) period T, s', *PERIOD_S)
        N = p.integer('N', 3, 'the position sensor is read every N fast periods (slow period N T)', *RATIO_N)
        loop = self._loop_parameters(p, T, N)
        controllers_file = p.string('controllers_file', '', 'discrete controllers (dr-ugv design '
                                    '--controllers-out); empty: synthesised from plant, model, pid, mbdr')
        self.max_age = p.double('max_sample_age', default_max_age(N, T),
                                'newest valid sample older than this (s) stops the loop: u = 0 V (0 '
                                f'disables; default: the larger of 1 s and {LOST_IN_A_ROW + 1} N T, '
                                f'{LOST_IN_A_ROW} lost slow samples in a row)', 0.0, 3600.0)
        self.sampled_refs = p.string('reference_mode', 'sampled', "sampled: a reference on every sample "
                                     "period, waited for (the stack's planner); latest: the newest reference "
                                     'stamped at or before the period, never waited for (cmd_vel_bridge, any '
                                     'planner)', ('sampled', 'latest')) == 'sampled'
        self.refs: dict[int, float] = {}     # latest mode: references by period, not yet in use
        command_topic = p.string('command_topic', '', 'a forward_command_controller\'s topic for u(k) as '
                                 'Float64MultiArray, {wheel}: this wheel (empty: none)')
        command_topic = command_topic.replace('{wheel}', wheel)
        self.command_scale = p.double('command_scale', 1.0, 'its unit per volt (1: effort in V; 1/battery: a '
                                      'duty cycle)', -1e3, 1e3)
        diag = p.double('diagnostics_period', 1.0, 'counters on /diagnostics every this many s of stamps '
                                                   '(0: never)', 0.0, 3600.0)
        if controllers_file:
            self.controllers = self._load(p, controllers_file, T, N)
        else:
            self.controllers = self._synthesise(p, loop, strategy)
        self.strategy, self.N, self.T = strategy, N, T
        try:
            self.loop = self._new_loop()
        except ValueError as err:      # a controllers file without an MBDR pair, for mbdr
            raise p.error('controllers_file', str(err)) from None
        self.clock_ = PeriodClock(T)
        self.r = 0.0
        self.k_last: int | None = None      # the newest period computed
        self._endpoints(wheel, diag)
        self.pub_hw = self.create_publisher(Float64MultiArray, command_topic, qos_profile_system_default) \
            if command_topic else None
        self.drive = self.pub_cmd if self.pub_hw is None else self.pub_hw     # the topic that moves the wheel
        self.held: list[tuple] = []                          # complete periods waiting for the actuator
        self.actuator_poll = self.create_timer(ACTUATOR_POLL_S, self._run_periods,
                                               clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.actuator_poll.cancel()
        self.get_logger().info(f'{strategy} controller for {self.joint}: T = {T} s, N = {N}')

    def _new_loop(self) -> LoopSupervisor:
        return LoopSupervisor(make_strategy(self.strategy, self.controllers), self.N, self.T, self.max_age)

    def _new_inputs(self) -> PeriodInputs:
        # the schedule starts the sequence of periods (a reference may come before it)
        topics = ('schedule', 'sample', 'ref') if self.sampled_refs else ('schedule', 'sample')
        return PeriodInputs(topics, leads=('schedule',), count=self.counters.inc)

    def on_active(self) -> None:
        """A restart (activated again) starts the loop afresh, at its next sample, from a zero reference."""
        if self.k_last is not None:
            self.loop, self.inputs, self.refs, self.r = self._new_loop(), self._new_inputs(), {}, 0.0
        self.held = []                      # what was held when deactivated is gone, and its poll with it
        self.actuator_poll.cancel()

    def stand_still(self) -> None:
        """0 V, stamped the period after the newest computed (or the node clock's, if none was)."""
        k = self.k_last + 1 if self.k_last is not None else self.clock_.floor_index(
            self.get_clock().now().nanoseconds)
        self.pub_cmd.publish(WheelCommand(header=Header(stamp=self.clock_.stamp(k), frame_id=self.joint),
                                          voltage=0.0))
        if self.pub_hw is not None:
            self.pub_hw.publish(Float64MultiArray(data=[0.0]))

    def on_teardown(self) -> None:
        """Stopped (SIGINT, SIGTERM) while it drives a robot's wheel: a last 0 on the forward controller's
        topic, which would otherwise hold the newest command for ever (waited for, at most 0.5 s)."""
        if self.active and getattr(self, 'pub_hw', None) is not None:
            self.pub_hw.publish(Float64MultiArray(data=[0.0]))
            self.pub_hw.wait_for_all_acked(Duration(nanoseconds=500_000_000))

    def _endpoints(self, wheel: str, diagnostics_period: float) -> None:
        """The counters, the period inputs, the publishers and the subscriptions."""
        self.counters = Counters(self, self.clock_, diagnostics_period, [
            'periods', 'samples_used', 'samples_missing', 'incomplete', 'skipped', 'rejected_nonfinite',
            'rejected_out_of_order', 'rejected_off_grid', 'repeated', 'stale', 'stale_periods', 'restarts',
            'actuator_unmatched'])
        self.inputs = self._new_inputs()
        self.pub_cmd = publisher(self, f'/{wheel}/voltage_cmd', WheelCommand)
        self.pub_state = publisher(self, f'/{wheel}/controller_state', ControllerState)
        subscription(self, '/sensor/schedule', TimeReference, self.on_schedule)
        subscription(self, '/sensor/wheel_speeds', JointState, self.on_sample)
        subscription(self, '/wheel_speed_ref', JointState, self.on_reference)

    @staticmethod
    def _loop_parameters(p: Params, T: float, N: int) -> dict:
        """The loop (a loop file's mapping) from the plant, model, pid and mbdr parameters."""
        plant = {'num': p.doubles('plant.num', EQ12['num'], 'process numerator, descending powers of s '
                                                             '(eq. 12: K rad/s per V; of z with plant.dt)'),
                 'den': p.doubles('plant.den', EQ12['den'], 'process denominator (eq. 12)')}
        dt = p.double('plant.dt', 0.0, 'process sample time, s (0: continuous; else the period: a discrete '
                      'process, e.g. with a transport delay)', 0.0, 10.0)
        return {
            'T': T, 'N': N,
            'plant': plant | ({'dt': dt} if dt else {}),
            'model': {'num': p.doubles('model.num', EQ12['num'], 'designer model numerator (default: eq. '
                                                                  '12, no mismatch; the paper\'s: [0.2])'),
                      'den': p.doubles('model.den', EQ12['den'], 'designer model denominator (paper\'s '
                                                                  'mismatch: [0.2, 1.0])')},
            'controller': {'kind': 'pid',
                           'Kp': p.double('pid.Kp', 6.0, 'PI gain Kp, V per rad/s (eq. 13)', -KP, KP),
                           'Ti': p.double('pid.Ti', 0.12, 'integral time Ti, s (.inf: none)', *TI_S,
                                          finite=False),
                           'Td': p.double('pid.Td', 0.0, 'derivative time Td, s', *TD_S),
                           'Nd': p.double('pid.Nd', DEFAULT_ND, 'derivative filter: the derivative acts '
                                          'through 1/(1 + s Td/Nd) (.inf: none)', *ND, low_open=True,
                                          finite=False)},
            'mbdr': {'variant': p.string('mbdr.variant', 'model-matching', 'MBDR G2 design',
                                         ('model-matching', 'ripple-free')),
                     'resample': p.string('mbdr.resample', 'log', 'M^NT from M^T', ('log', 'hold'))},
        }

    @staticmethod
    def _load(p: Params, path: str, T: float, N: int) -> Controllers:
        try:
            controllers = load_controllers(path)
        except ControllersFileError as err:
            raise p.error('controllers_file', str(err)) from None
        for name, value, given in (('period', T, controllers.T), ('N', N, controllers.N)):
            if not math.isclose(value, given, rel_tol=1e-12):
                raise p.error(name, f'{value}, but the controllers file {path} is designed for {given}')
        return controllers

    def _synthesise(self, p: Params, loop: dict, strategy: str) -> Controllers:
        # Imported here: python-control costs about a second of start-up, which a node given its
        # controllers file does not pay.
        from dr_ugv_control.loopfile import parse_loop
        from dr_ugv_control.synthesis import SynthesisError, design
        try:
            des = design(parse_loop(loop, 'parameters')).require(strategy)
        except (LoopFileError, SynthesisError) as err:
            raise p.error(_parameter(err.key), err.message) from None
        unstable = [z for z in des.MT.poles() if abs(z) >= 1.0]
        if unstable:
            raise ConfigError(self.get_name(), "parameters 'pid.*', 'model.*': unstable design: the closed "
                                               f"loop M^T has poles {np.round(unstable, 4).tolist()}")
        return des.controllers

    # -- inputs ------------------------------------------------------------------------------------
    def _value(self, msg: JointState, field: str) -> float | None:
        """The joint's value in ``field``, or None (counted) when missing or not finite."""
        try:
            value = float(getattr(msg, field)[msg.name.index(self.joint)])
        except (ValueError, IndexError):
            value = math.nan
        if not math.isfinite(value):
            self.counters.inc('rejected_nonfinite')
            return None
        return value

    def on_schedule(self, msg: TimeReference) -> None:
        self._offer('schedule', msg, msg.source == 'sample')

    def on_sample(self, msg: JointState) -> None:
        self._offer('sample', msg, self._value(msg, 'velocity'))

    def on_reference(self, msg: JointState) -> None:
        value = self._value(msg, 'velocity')
        if self.sampled_refs:
            self._offer('ref', msg, value)
            return
        k = self.clock_.index(msg.header.stamp)
        if k is None:
            self.counters.inc('rejected_off_grid')
        elif value is not None:
            self.refs[k] = value          # a later reference for the same period replaces it

    def _offer(self, topic: str, msg, value) -> None:
        if self.inputs.offer(topic, self.clock_.index(msg.header.stamp), value) == 'new':
            self._run_periods()

    def _run_periods(self) -> None:
        """Compute the complete periods, in order, once the actuator listens; until then hold the newest
        (a later one closes it: see the module doc)."""
        needs = _needs if self.sampled_refs else _needs_no_ref
        while (period := self.inputs.take(needs)) is not None:
            self.held.append(period)
        if not self.held:
            return
        if not self.drive.get_subscription_count():
            for k, have, complete in self.held[:-1]:
                self.compute(k, have, complete, actuated=False)
            self.held = self.held[-1:]
            if self.actuator_poll.is_canceled():
                self.actuator_poll.reset()
            return
        self.actuator_poll.cancel()
        held, self.held = self.held, []
        for period in held:
            self.compute(*period)

    # -- periods -----------------------------------------------------------------------------------
    def compute(self, k: int, have: dict, complete: bool, actuated: bool = True) -> None:
        """Period k from its inputs; one that was lost (real time only) is computed with what it has: a
        missing sample is a lost sample, a missing reference is held; one that had no actuator gets 0 V."""
        if not complete:
            self.counters.inc('incomplete' if 'schedule' in have else 'skipped')
        sampled = have.get('schedule', False)
        y = have.get('sample') if sampled else None
        if not self.sampled_refs and self.refs and min(self.refs) <= k:
            have['ref'] = self.refs[max(j for j in self.refs if j <= k)]
            self.refs = {j: v for j, v in self.refs.items() if j > k}
        if have.get('ref') is not None:
            self.r = have['ref']
        loop = self.loop
        if actuated:
            u = loop.step(k, self.r, y, sampled)
        else:
            self.counters.inc('actuator_unmatched')      # nothing moved the wheel: the loop waits, 0 V
            u = 0.0
        if not math.isnan(loop.stopped_age):
            self.get_logger().warn(f'newest sample is {loop.stopped_age:.3g} s old at '
                                   f't = {self.clock_.seconds(k):.3f} s: loop stopped, 0 V')
        self.k_last = k
        header = Header(stamp=self.clock_.stamp(k), frame_id=self.joint)
        self.pub_cmd.publish(WheelCommand(header=header, voltage=u))
        if self.pub_hw is not None:
            self.pub_hw.publish(Float64MultiArray(data=[self.command_scale * u]))
        signals = {**NO_SIGNALS, **{name: float(v) for name, v in loop.signals.items()}}
        self.pub_state.publish(ControllerState(
            header=header, reference=self.r, measurement=math.nan if y is None else y, command=u,
            running=bool(loop.running), **signals))
        self.counters.tick(k, lambda: loop.counts)


def _needs(k: int, have: dict) -> tuple[str, ...]:
    """A period needs its schedule; a ``sample`` period also the sample and the reference."""
    if 'schedule' not in have:
        return ('schedule',)
    return ('sample', 'ref') if have['schedule'] else ()


def _needs_no_ref(k: int, have: dict) -> tuple[str, ...]:
    """reference_mode latest: a period needs its schedule, a ``sample`` period also the sample."""
    if 'schedule' not in have:
        return ('schedule',)
    return ('sample',) if have['schedule'] else ()


main = node_main(WheelControllerNode)


if __name__ == '__main__':
    raise SystemExit(main())
