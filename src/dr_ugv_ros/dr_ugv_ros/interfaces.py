"""The stack's ROS interface, one table: every topic with its type, QoS, publishers, rate and meaning.

The nodes' publishers, the process graph and its start checks, the recorder's topic list, the bag
verification and analysis and the topic table of docs/guide.md all come from :data:`TOPICS` (a test checks
each against it; a DDS test checks the running graph's publishers). No ROS import: the table is plain
data, read by code that must not wait for rclpy (``dr-ugv --help``, the bag analysis).

Names: every topic but /clock is relative in the nodes (``odom``, ``cmd_vel``, …), so that
``-r __ns:=/robot1`` puts a whole stack under one namespace; the table names each as in the root namespace.

QoS (:data:`POLICIES`, plain data; :mod:`.qos` makes rclpy profiles of them). A publisher offers ``stream``,
every message of the topic counts (reliable, transient local, keep last :data:`DEPTH`), or ``latest``, only
the newest one does (reliable, transient local, keep last 1): either matches any subscriber. A subscription
on an input that a node outside the stack may publish requests what every ROS publisher offers: ``sensor``
(rclpy's qos_profile_sensor_data: best effort, volatile, keep last 5) or ``command`` (rclpy's default,
reliable, volatile, keep last 10). Within a graph of the stack's own nodes, :func:`graph_qos_overrides`
sets each such subscription to its publisher's profile through ROS 2's QoS override parameters, so that
a reader that matched before its writer still gets every message (the writer resends its history to a
transient-local reader only). docs/architecture.md, QoS.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ['Action', 'ACTIONS', 'FOLLOW_PATH',
           'Topic', 'TOPICS', 'BY_NAME', 'PERIOD_TOPICS', 'PUBLISH_COUNTS', 'HELD_REPORTS', 'PROGRESS',
           'RUN_OUTCOME', 'EVERY_NODE', 'OUTSIDE', 'WHEELS', 'DEPTH', 'POLICIES', 'GLOBAL', 'topic',
           'publishers', 'subscription_profile', 'graph_qos_overrides', 'resolved', 'canonical',
           'markdown_table']

WHEELS = ('left', 'right')
EVERY_NODE = '*'
OUTSIDE = 'outside'     # a publisher outside the stack: another planner, teleop, a test

# How far back a stream's writer keeps what it published: what it can resend to a reader that missed it
DEPTH = 1000
# QoS profiles by name, as plain data (rclpy's policy names, lower case)
POLICIES: dict[str, dict[str, Any]] = {
    name: {'reliability': reliability, 'durability': durability, 'history': 'keep_last', 'depth': depth}
    for name, reliability, durability, depth in (
        ('stream', 'reliable', 'transient_local', DEPTH),
        ('latest', 'reliable', 'transient_local', 1),
        ('sensor', 'best_effort', 'volatile', 5),
        ('command', 'reliable', 'volatile', 10))}
# Names that stay absolute under a namespace: one simulated clock per domain, as ROS has it
GLOBAL = frozenset({'/clock'})

# The topics of run integrity (docs/architecture.md), read by nodes, runner, recorder and analysis alike.
PUBLISH_COUNTS = '/publish_counts'
HELD_REPORTS = '/recorder/held_reports'
PROGRESS = '/recorder/progress'
RUN_OUTCOME = '/run_outcome'


@dataclass(frozen=True)
class Topic:
    """One topic. ``publishers``: node names (``*``: every node of the stack; ``outside``: a node outside the
    stack; empty: the runner).
    ``per_period``: exactly one message per fast period, from the first period to the last (the recorder's
    progress and the bag verification count them). ``recorded``: written into a run's bag.
    ``subscribers``: the stack's nodes that read it (the recorder reads every recorded topic). ``inlet``:
    ``sensor`` or ``command`` for an input that a node outside the stack may publish (a driver, a sensor,
    Nav2, teleop): the profile its subscriptions request (:data:`POLICIES`); empty: read only from the
    stack, with the publisher's profile. ``robot``: published only in a robot's graph (offered in every
    graph, so that its publishers are as the table says)."""

    name: str
    type: str
    qos: str
    publishers: tuple[str, ...]
    rate: str
    what: str
    per_period: bool = False
    recorded: bool = True
    subscribers: tuple[str, ...] = ()
    inlet: str = ''
    robot: bool = False

    @property
    def from_stack(self) -> bool:
        """Only the stack's nodes publish it: a reader may ask for their whole history (transient local),
        which a volatile writer outside the stack (Nav2, teleop) would not match."""
        return OUTSIDE not in self.publishers

    @property
    def relative(self) -> str:
        """The name the nodes use: relative to their namespace, but for :data:`GLOBAL` ones."""
        return self.name if self.name in GLOBAL else self.name.lstrip('/')


def _wheel_topics(suffix: str, type_: str, what: str, **kwargs) -> tuple[Topic, ...]:
    return tuple(Topic(f'/{w}/{suffix}', type_, 'stream', (f'{w}_wheel_controller',), 'every T', what, True,
                       **kwargs) for w in WHEELS)


SIM, GATE, PLANNER, BRIDGE = ('diff_drive_sim',), ('sensor_gate',), ('pure_pursuit',), ('cmd_vel_bridge',)
ODOMETRY = ('wheel_odometry',)
CONTROLLERS = tuple(f'{w}_wheel_controller' for w in WHEELS)
TOPICS: tuple[Topic, ...] = (
    Topic('/clock', 'rosgraph_msgs/msg/Clock', 'stream', SIM, 'every T',
          'simulated time (lockstep) → pure_pursuit, recorder', True),
    Topic('/odom', 'nav_msgs/msg/Odometry', 'stream', SIM, 'every T',
          'ground-truth pose and twist, `odom` → `base_link` → sensor_gate', True, subscribers=GATE,
          inlet='sensor'),
    Topic('/wheel_encoders', 'sensor_msgs/msg/JointState', 'stream', SIM, 'every T',
          'measured wheel speeds → sensor_gate', True, subscribers=GATE, inlet='sensor'),
    Topic('/joint_states', 'sensor_msgs/msg/JointState', 'stream', SIM, 'every T',
          'true wheel angle and speed; applied voltage in effort → wheel_odometry (on a robot: '
          'joint_state_broadcaster\'s → sensor_gate too)', True, subscribers=ODOMETRY + GATE, inlet='sensor'),
    Topic('/wheel_odometry/odom', 'nav_msgs/msg/Odometry', 'stream', ODOMETRY, 'every T',
          'the wheel odometry (diff_drive_controller\'s), beside the ground truth; on a robot `odom`', True),
    Topic('/wheel_currents', 'sensor_msgs/msg/JointState', 'stream', SIM, 'every T',
          'mean armature current of the period (effort, A)', True),
    Topic('/tf', 'tf2_msgs/msg/TFMessage', 'stream', SIM, 'every T',
          '`odom` → `base_link`, at the pose of /odom', True),
    Topic('/sensor/pose', 'geometry_msgs/msg/PoseStamped', 'stream', GATE, 'passed samples',
          'the position sample → pure_pursuit', subscribers=PLANNER, inlet='sensor'),
    Topic('/sensor/wheel_speeds', 'sensor_msgs/msg/JointState', 'stream', GATE, 'passed samples',
          'the gated wheel speeds → wheel controllers', subscribers=CONTROLLERS, inlet='sensor'),
    Topic('/sensor/schedule', 'sensor_msgs/msg/TimeReference', 'stream', GATE, 'every T',
          '`sample` or `none` for the period → wheel controllers', True, subscribers=CONTROLLERS,
          inlet='sensor'),
    Topic('/sensor/slots', 'sensor_msgs/msg/TimeReference', 'stream', GATE, 'every T, on a robot',
          'one period ahead: whether the next slot (stamped with its end) is a sample slot → a sensor '
          'driver', robot=True),
    Topic('/sensor/energy', 'dr_ugv_msgs/msg/SensorEnergy', 'stream', GATE, 'every T',
          'samples, lost samples, measurements, sensor energy (J), so far', True),
    Topic('/wheel_speed_ref', 'sensor_msgs/msg/JointState', 'stream', PLANNER + BRIDGE,
          'each position sample (planner), each command (bridge)',
          'wheel-speed references (velocity, rad/s) → wheel controllers', subscribers=CONTROLLERS,
          inlet='command'),
    Topic('/plan', 'nav_msgs/msg/Path', 'latest', (OUTSIDE,), 'at will',
          'a new path → pure_pursuit, followed from the first position sample at or after its stamp',
          subscribers=PLANNER, inlet='command'),
    Topic('/path', 'nav_msgs/msg/Path', 'latest', PLANNER, 'at start, on each new path', 'the path followed'),
    Topic('/cmd_vel', 'geometry_msgs/msg/TwistStamped', 'stream', PLANNER + (OUTSIDE,),
          'each position sample (planner, with publish_cmd_vel)',
          'body twist (v m/s, omega rad/s) → cmd_vel_bridge', subscribers=BRIDGE, inlet='command'),
    Topic('/pursuit/lookahead_point', 'geometry_msgs/msg/PointStamped', 'stream', PLANNER,
          'each position sample', 'the carrot'),
    Topic('/pursuit/tracking', 'dr_ugv_msgs/msg/PursuitTracking', 'stream', PLANNER,
          'each position sample', 'cross-track and heading error (m, rad), progress, remaining length (m), '
          'v, omega, path index, mode, goal reached'),
    *_wheel_topics('voltage_cmd', 'dr_ugv_msgs/msg/WheelCommand',
                   'the command u(k) (V) → diff_drive_sim', subscribers=SIM, inlet='command'),
    *_wheel_topics('controller_state', 'dr_ugv_msgs/msg/ControllerState',
                   'r, y, u, running and the strategy\'s signals (output used, model output, error, slow '
                   'output)'),
    Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', 'stream', (EVERY_NODE,),
          'every second of stamps', 'counters: rejected NaN/inf, out of order, stale, …'),
    Topic(PUBLISH_COUNTS, 'diagnostic_msgs/msg/DiagnosticArray', 'latest', (EVERY_NODE,),
          'once, when it stops', 'messages the node published per topic, stamped with its last period'),
    Topic(PROGRESS, 'sensor_msgs/msg/TimeReference', 'latest', ('recorder',),
          'every 10 periods (and within 50 ms)',
          'newest period of which the recorder holds every per-period message → diff_drive_sim, runner',
          recorded=False, subscribers=SIM),
    Topic(HELD_REPORTS, 'diagnostic_msgs/msg/DiagnosticStatus', 'latest', ('recorder',), 'as reports arrive',
          'the nodes whose reported messages the recorder holds → each stopping node', recorded=False),
    Topic(RUN_OUTCOME, 'diagnostic_msgs/msg/DiagnosticStatus', 'latest', (), 'once, at the end',
          '`goal`, `duration_limit` or `aborted` (node, exit code, error line), said by the runner'),
)
BY_NAME = {t.name: t for t in TOPICS}


@dataclass(frozen=True)
class Action:
    """An action the stack serves (relative in its server, as the topics): name, type, server, meaning."""

    name: str
    type: str
    server: str
    what: str

    @property
    def topics(self) -> tuple[str, str]:
        """The topics its server publishes (rcl_action's names): feedback and goal status."""
        return f'{self.name}/_action/feedback', f'{self.name}/_action/status'


FOLLOW_PATH = Action('/follow_path', 'nav2_msgs/action/FollowPath', 'pure_pursuit',
                     'follow a path (as Nav2\'s controller_server): feedback at each position sample, '
                     'succeeded at the goal, aborted by a new goal or a /plan, a cancel stops the robot')
ACTIONS = (FOLLOW_PATH,)
PERIOD_TOPICS = tuple(t.name for t in TOPICS if t.per_period)


def topic(name: str) -> Topic:
    """The table's entry for ``name`` (KeyError for a topic the stack does not have)."""
    return BY_NAME[name]


def publishers(name: str, nodes: set[str]) -> set[str]:
    """Which of the nodes ``nodes`` publish ``name``."""
    pubs = BY_NAME[name].publishers
    return set(nodes) if EVERY_NODE in pubs else set(nodes) & set(pubs)


def resolved(name: str, namespace: str) -> str:
    """Where table topic ``name`` is for a stack under ``namespace`` (``''`` or ``/``: the root)."""
    namespace = namespace.rstrip('/')
    return name if name in GLOBAL or not namespace else namespace + name


def canonical(name: str, namespace: str) -> str:
    """The table's name of topic ``name`` of a stack under ``namespace`` (the inverse of :func:`resolved`)."""
    namespace = namespace.rstrip('/')
    return name[len(namespace):] if namespace and name.startswith(namespace + '/') else name


def subscription_profile(name: str) -> str:
    """The :data:`POLICIES` name a stack node's subscription to ``name`` requests (before overrides)."""
    t = BY_NAME[name]
    return t.inlet or t.qos


def graph_qos_overrides(node: str, namespace: str = '',
                        foreign: frozenset[str] = frozenset()) -> dict[str, Any]:
    """The QoS override parameters of ``node`` in a graph of the stack (under ``namespace``): each input of
    ``node`` that only the stack's nodes publish (or a test's stand-in for them) gets its publisher's profile
    (reliable, transient local, its depth), so that no message is lost to a reader that matched before the
    writer did. An input that a node outside the stack publishes (``/plan``, ``/cmd_vel``) keeps its
    foreign-friendly profile; so does every input of a node started on its own, without these, and each
    topic of ``foreign``: those that a node outside the stack publishes in this graph (a robot's drivers)."""
    params = {}
    for t in TOPICS:
        if node in t.subscribers and t.inlet and t.from_stack and t.name not in foreign:
            prefix = f'qos_overrides.{resolved(t.name, namespace)}.subscription.'
            params.update({prefix + policy: POLICIES[t.qos][policy]
                           for policy in ('reliability', 'durability', 'depth')})
    return params


def markdown_table() -> str:
    """The topic table of docs/guide.md."""
    rows = ['| topic | type | from | what | offered | read as | when |', '|---|---|---|---|---|---|---|']
    for t in TOPICS:
        who = 'every node' if EVERY_NODE in t.publishers else ', '.join(t.publishers) or 'runner'
        who = who.replace(OUTSIDE, 'another node (Nav2, teleop, …)')
        kind = t.type.replace('/msg/', '/')
        rows.append(f'| `{t.name}` | {kind} | {who} | {t.what} | {t.qos} | {t.inlet or t.qos} | {t.rate} |')
    return '\n'.join(rows)


if __name__ == '__main__':
    print(markdown_table())
