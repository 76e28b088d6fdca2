"""The nodes a robot runs as managed lifecycle nodes, driven as nav2_lifecycle_manager drives them.

The manager here is nav2's, in its shape (navigation2 jazzy): nav2_util/src/lifecycle_service_client.cpp
calls ``<node>/change_state`` with the transition's id and then ``<node>/get_state``, and
nav2_lifecycle_manager/src/lifecycle_manager.cpp (``changeStateForNode``) takes a transition as done only if
the call succeeded and the state is the one ``transition_state_map_`` expects; its clients use
``rclcpp::SystemDefaultsQoS()`` (nav2_util/include/nav2_util/service_client.hpp). ``shutdownAllNodes`` is
deactivate, cleanup, unconfigured shutdown. Each node is its installed executable with ``autostart: false``,
fed at wall-clock pace by the shapes of what would feed it on a robot; what its command topic carries is
checked in every state.
"""
from __future__ import annotations

import signal
import threading
import time

import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from neighbours import ForeignNode, keep_last
from rclpy.qos import qos_profile_system_default
from rosproc import ros_env, start
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import Float64MultiArray

from dr_ugv_control.strategies import make_strategy
from dr_ugv_control.supervisor import LoopSupervisor
from dr_ugv_control.synthesis import design
from dr_ugv_ros.periods import PeriodClock

from conftest import UGV, parse_loop

T = 0.1
CLOCK = PeriodClock(T)
WINDOW = 0.6        # s of feeding in each state: six periods
# nav2_lifecycle_manager: transition_state_map_
GOAL = {Transition.TRANSITION_CONFIGURE: State.PRIMARY_STATE_INACTIVE,
        Transition.TRANSITION_CLEANUP: State.PRIMARY_STATE_UNCONFIGURED,
        Transition.TRANSITION_ACTIVATE: State.PRIMARY_STATE_ACTIVE,
        Transition.TRANSITION_DEACTIVATE: State.PRIMARY_STATE_INACTIVE,
        Transition.TRANSITION_UNCONFIGURED_SHUTDOWN: State.PRIMARY_STATE_FINALIZED,
        Transition.TRANSITION_INACTIVE_SHUTDOWN: State.PRIMARY_STATE_FINALIZED,
        Transition.TRANSITION_ACTIVE_SHUTDOWN: State.PRIMARY_STATE_FINALIZED}
ECHO = keep_last(10)       # ros2 topic echo, rviz: reliable, volatile


class Manager(ForeignNode):
    """nav2_lifecycle_manager's service calls for one node."""

    def __init__(self, node_name: str):
        super().__init__('lifecycle_manager_test')
        self.change = self.node.create_client(ChangeState, f'{node_name}/change_state',
                                              qos_profile=qos_profile_system_default)
        self.state = self.node.create_client(GetState, f'{node_name}/get_state',
                                             qos_profile=qos_profile_system_default)

    def _call(self, client, request, timeout: float = 10.0):
        assert client.wait_for_service(timeout_sec=20.0), client.srv_name
        future = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert future.done(), f'{client.srv_name}: no answer in {timeout} s'
        return future.result()

    def connect(self) -> None:
        """get_state until it is answered: a request sent just as the client discovers the service can go
        unanswered (the server has not matched the client's reader yet: rmw_fastrtps's service discovery
        race); nav2's client, waiting on get_state at construction, meets the same."""
        for _ in range(5):
            try:
                self._call(self.state, GetState.Request(), timeout=2.0)
                return
            except AssertionError:
                continue
        raise AssertionError(f'{self.state.srv_name}: never answered')

    def get_state(self) -> int:
        return self._call(self.state, GetState.Request()).current_state.id

    def change_state(self, transition: int) -> bool:
        """changeStateForNode: the call succeeds and the node is in the transition's goal state."""
        ok = self._call(self.change, ChangeState.Request(transition=Transition(id=transition))).success
        return ok and self.get_state() == GOAL[transition]


class Feeder:
    """Publishes ``feed(k, stamp)`` once per period of the wall-clock grid, in a thread."""

    def __init__(self, feed):
        self.feed, self.done = feed, threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        last = None
        while not self.done.is_set():
            k = CLOCK.floor_index(time.time_ns())
            if k != last:
                last = k
                self.feed(k, CLOCK.stamp(k))
            time.sleep(0.01)

    def close(self) -> None:
        self.done.set()
        self.thread.join(2)


def joints(stamp, velocity: list[float]) -> JointState:
    msg = JointState(name=['left_wheel_joint', 'right_wheel_joint'], velocity=velocity)
    msg.header.stamp = stamp
    return msg


def wheel_controller(m: Manager):
    """As the stand-in robot's inputs would come: the gate's schedule and sample every period (N = 1),
    the planner's reference; the command goes to a forward_command_controller (SystemDefaultsQoS)."""
    pubs = [m.node.create_publisher(t, name, 10) for t, name in (
        (JointState, '/wheel_speed_ref'), (TimeReference, '/sensor/schedule'),
        (JointState, '/sensor/wheel_speeds'))]

    def feed(k, stamp):
        schedule = TimeReference(time_ref=stamp, source='sample')
        schedule.header.stamp = stamp
        msgs = (joints(stamp, [1.0, 1.0]), schedule, joints(stamp, [0.0, 0.0]))
        for pub, msg in zip(pubs, msgs, strict=True):
            pub.publish(msg)
    m.listen('/left_wheel_effort_controller/commands', Float64MultiArray, qos_profile_system_default, 'out')
    return feed, lambda msg: list(msg.data) == [0.0]


def cmd_vel_bridge(m: Manager):
    """teleop_twist_keyboard's TwistStamped (create_publisher(type, 'cmd_vel', 10))."""
    pub = m.node.create_publisher(TwistStamped, '/cmd_vel', 10)

    def feed(k, stamp):
        msg = TwistStamped()
        msg.header.stamp = stamp
        msg.twist.linear.x = 0.05
        pub.publish(msg)
    m.listen('/wheel_speed_ref', JointState, ECHO, 'out')
    return feed, lambda msg: list(msg.velocity) == [0.0, 0.0]


def pure_pursuit(m: Manager):
    """The gate's position samples (/sensor/pose), at the H path's start."""
    pub = m.node.create_publisher(PoseStamped, '/sensor/pose', 10)

    def feed(k, stamp):
        msg = PoseStamped()
        msg.header.stamp, msg.header.frame_id = stamp, 'odom'
        msg.pose.orientation.w = 1.0
        pub.publish(msg)
    m.listen('/wheel_speed_ref', JointState, ECHO, 'out')
    return feed, lambda msg: list(msg.velocity) == [0.0, 0.0]


def sensor_gate(m: Manager):
    """A motion capture's PoseStamped (sensor-data QoS) and joint_state_broadcaster's /joint_states; the
    gate's schedule is its output, its 'stand still' a /sensor/slots 'none'."""
    from rclpy.qos import qos_profile_sensor_data
    pose = m.node.create_publisher(PoseStamped, '/mocap', qos_profile_sensor_data)
    states = m.node.create_publisher(JointState, '/joint_states', qos_profile_system_default)

    def feed(k, stamp):
        now = PoseStamped()      # stamped now, inside the slot that ends at the next t_k
        now.header.stamp.sec, now.header.stamp.nanosec = divmod(time.time_ns(), 1_000_000_000)
        now.pose.orientation.w = 1.0
        pose.publish(now)
        states.publish(joints(now.header.stamp, [0.5, 0.5]))
    m.listen('/sensor/schedule', TimeReference, ECHO, 'out')
    m.listen('/sensor/slots', TimeReference, ECHO, 'slots')
    return feed, None


NODES = {
    'wheel_controller': (('dr_ugv_control', 'wheel_controller', 'left_wheel_controller'), wheel_controller,
                         ['strategy:=fast', 'N:=1',
                          'command_topic:=/{wheel}_wheel_effort_controller/commands'],
                         Transition.TRANSITION_ACTIVE_SHUTDOWN),
    'cmd_vel_bridge': (('dr_ugv_control', 'cmd_vel_bridge', 'cmd_vel_bridge'), cmd_vel_bridge, [],
                       Transition.TRANSITION_INACTIVE_SHUTDOWN),
    'pure_pursuit': (('dr_ugv_pursuit', 'pure_pursuit', 'pure_pursuit'), pure_pursuit, [],
                     Transition.TRANSITION_UNCONFIGURED_SHUTDOWN),
    'sensor_gate': (('dr_ugv_sim', 'sensor_gate', 'sensor_gate'), sensor_gate,
                    ['source:=robot', 'pose_topic:=/mocap', 'N:=2'], Transition.TRANSITION_ACTIVE_SHUTDOWN),
}


def fresh_commands(n: int) -> list[float]:
    """A fresh fast PI loop's first n commands (core), reference 1, measured 0, a sample every period."""
    loop = LoopSupervisor(make_strategy('fast', design(parse_loop({**UGV, 'N': 1})).controllers), 1, T)
    return [loop.step(k, 1.0, 0.0, True) for k in range(n)]


@pytest.mark.parametrize('kind', list(NODES))
def test_every_transition_through_the_lifecycle_services_and_what_the_output_carries(kind):
    (pkg, exe, name), inputs, params, shutdown = NODES[kind]
    args = ['-r', f'__node:={name}', '-p', 'autostart:=false', '-p', f'period:={T}']
    for p in params:
        args += ['-p', p]
    proc = start(pkg, exe, ros_env(), *args)
    with Manager(name) as m:
        feed, is_zero = inputs(m)
        feeder = Feeder(feed)
        out = lambda: m.get('out')        # noqa: E731
        topic = {'wheel_controller': '/left_wheel_effort_controller/commands',
                 'sensor_gate': '/sensor/schedule'}.get(kind, '/wheel_speed_ref')

        def quiet() -> None:
            n = len(out())
            time.sleep(WINDOW)
            assert len(out()) == n, f'{kind} published while not active: {out()[n:]}'

        def flows(n: int) -> list:
            """What came since the n-th message (counted before the activation), WINDOW s on."""
            time.sleep(WINDOW)
            assert len(out()) - n >= 3, f'{kind}: {len(out()) - n} messages in {WINDOW} s while active'
            return out()[n:]

        stops = 'slots' if is_zero is None else 'out'       # where a stop goes
        stop = (lambda msg: msg.source == 'none') if is_zero is None else is_zero

        def stands_still(n: int) -> None:
            """Since the n-th message of the stop topic (counted before the transition): one more at
            least, the last a stop, then nothing."""
            time.sleep(0.3)             # what was in flight before the transition
            got = m.get(stops)[n:]
            assert got and stop(got[-1]), f'{kind}: its last message after the transition is not a stop'
            quiet()

        try:
            m.connect()
            assert m.get_state() == State.PRIMARY_STATE_UNCONFIGURED
            assert m.node.count_publishers(topic) == 0       # nothing made before configure
            quiet()
            for cycle in range(2):      # configured twice: cleanup releases, configure makes again
                assert m.change_state(Transition.TRANSITION_CONFIGURE)
                assert m.node.count_publishers(topic) == 1
                quiet()
                for _ in range(2):      # activated twice: a restart is afresh
                    n = len(out())
                    assert m.change_state(Transition.TRANSITION_ACTIVATE)
                    got = flows(n)
                    if kind == 'wheel_controller':
                        running = [msg.data[0] for msg in got if msg.data[0] != 0.0][:3]
                        assert running == pytest.approx(fresh_commands(3), abs=1e-12)
                    n = len(m.get(stops))
                    assert m.change_state(Transition.TRANSITION_DEACTIVATE)
                    stands_still(n)
                if cycle == 0 or shutdown == Transition.TRANSITION_UNCONFIGURED_SHUTDOWN:
                    assert m.change_state(Transition.TRANSITION_CLEANUP)
                    time.sleep(0.3)
                    assert m.node.count_publishers(topic) == 0
                    quiet()
            if shutdown == Transition.TRANSITION_ACTIVE_SHUTDOWN:
                n = len(out())
                assert m.change_state(Transition.TRANSITION_ACTIVATE)
                flows(n)
            n = len(m.get(stops))
            assert m.change_state(shutdown)
            if shutdown == Transition.TRANSITION_ACTIVE_SHUTDOWN:
                stands_still(n)
            else:
                quiet()
            assert m.node.count_publishers(topic) == 0     # released; the finalized node stays up
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=20) == 0
            err = proc.stderr.read()
            assert 'Traceback' not in err and 'ERROR' not in err, err
        finally:
            feeder.close()
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def test_a_bad_parameter_fails_configure_with_the_line_that_names_it_and_the_node_stays_unconfigured():
    proc = start('dr_ugv_control', 'wheel_controller', ros_env(), '-r', '__node:=left_wheel_controller',
                 '-p', 'autostart:=false', '-p', 'strategy:=pid2')
    try:
        with Manager('left_wheel_controller') as m:
            m.connect()
            assert m.get_state() == State.PRIMARY_STATE_UNCONFIGURED
            assert not m.change_state(Transition.TRANSITION_CONFIGURE)
            assert m.get_state() == State.PRIMARY_STATE_UNCONFIGURED
            assert m.node.count_publishers('/left/voltage_cmd') == 0
            assert m.change_state(Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
        err = proc.stderr.read()
        assert "parameter 'strategy': unknown value 'pid2'" in err, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_a_wheel_controller_stopped_by_a_signal_leaves_its_wheel_a_zero_command():
    """forward_command_controller holds the newest command: the controller's last word is 0."""
    proc = start('dr_ugv_control', 'wheel_controller', ros_env(), '-r', '__node:=left_wheel_controller',
                 '-p', 'strategy:=fast', '-p', 'N:=1', '-p', 'command_topic:=/wheel_effort/commands')
    try:
        with Manager('left_wheel_controller') as m:
            feed, _ = wheel_controller(m)
            m.listen('/wheel_effort/commands', Float64MultiArray, qos_profile_system_default, 'out')
            feeder = Feeder(feed)
            try:
                deadline = time.monotonic() + 20
                while len(m.get('out')) < 5 and time.monotonic() < deadline:
                    time.sleep(0.05)
                assert all(msg.data[0] != 0.0 for msg in m.get('out')[-3:])    # driving
                proc.send_signal(signal.SIGINT)
                assert proc.wait(timeout=20) == 0
                time.sleep(0.2)
                assert list(m.get('out')[-1].data) == [0.0]
            finally:
                feeder.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_the_stack_names_as_managed_exactly_the_executables_whose_nodes_are():
    """The launch file hands dr_ugv_bringup.stack's managed nodes to nav2_lifecycle_manager: each must have
    the lifecycle services, and each that has them must be handed over (else it would never start)."""
    from dr_ugv_bringup.stack import MANAGED_EXECUTABLES, NODE_TABLE
    from dr_ugv_experiments.nodes.graph_host import node_class
    from dr_ugv_ros.lifecycle import ManagedNode
    managed = {exe for _, pkg, exe, _ in NODE_TABLE if issubclass(node_class(pkg, exe)[0], ManagedNode)}
    assert managed == MANAGED_EXECUTABLES
