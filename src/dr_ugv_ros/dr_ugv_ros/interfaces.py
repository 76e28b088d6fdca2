"""The stack's ROS interface, one table: every topic with its type, QoS, publishers, rate and meaning.

The nodes' publishers, the process graph and its start checks, the recorder's topic list, the bag
verification and analysis and the README's topic table all come from :data:`TOPICS` (a test checks each
against it; a DDS test checks the running graph's publishers). No ROS import: the table is plain data,
read by code that must not wait for rclpy (``dr-ugv --help``, the bag analysis).

QoS names (:mod:`.qos`): ``stream``, every message of the topic counts (reliable, transient local, keep
last :data:`.qos.DEPTH`); ``latest``, only the newest one does (reliable, transient local, keep last 1).
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ['Topic', 'TOPICS', 'BY_NAME', 'PERIOD_TOPICS', 'PUBLISH_COUNTS', 'HELD_REPORTS', 'PROGRESS',
           'RUN_OUTCOME', 'EVERY_NODE', 'OUTSIDE', 'WHEELS', 'topic', 'publishers', 'markdown_table']

WHEELS = ('left', 'right')
EVERY_NODE = '*'
OUTSIDE = 'outside'     # a publisher outside the stack: another planner, teleop, a test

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
    progress and the bag verification count them). ``recorded``: written into a run's bag."""

    name: str
    type: str
    qos: str
    publishers: tuple[str, ...]
    rate: str
    what: str
    per_period: bool = False
    recorded: bool = True


def _wheel_topics(suffix: str, type_: str, what: str) -> tuple[Topic, ...]:
    return tuple(Topic(f'/{w}/{suffix}', type_, 'stream', (f'{w}_wheel_controller',), 'every T', what, True)
                 for w in WHEELS)


SIM, GATE, PLANNER, BRIDGE = ('diff_drive_sim',), ('sensor_gate',), ('pure_pursuit',), ('cmd_vel_bridge',)
TOPICS: tuple[Topic, ...] = (
    Topic('/clock', 'rosgraph_msgs/msg/Clock', 'stream', SIM, 'every T',
          'simulated time (lockstep) → pure_pursuit, recorder', True),
    Topic('/odom', 'nav_msgs/msg/Odometry', 'stream', SIM, 'every T',
          'ground-truth pose and twist, `odom` → `base_link` → sensor_gate', True),
    Topic('/wheel_encoders', 'sensor_msgs/msg/JointState', 'stream', SIM, 'every T',
          'measured wheel speeds → sensor_gate', True),
    Topic('/joint_states', 'sensor_msgs/msg/JointState', 'stream', SIM, 'every T',
          'true wheel angle and speed; applied voltage in effort', True),
    Topic('/wheel_currents', 'sensor_msgs/msg/JointState', 'stream', SIM, 'every T',
          'mean armature current of the period (effort, A)', True),
    Topic('/tf', 'tf2_msgs/msg/TFMessage', 'stream', SIM, 'every T',
          '`odom` → `base_link` (where tf2_msgs is installed: it has no pip wheel)', True),
    Topic('/sensor/pose', 'geometry_msgs/msg/PoseStamped', 'stream', GATE, 'passed samples',
          'the position sample → pure_pursuit'),
    Topic('/sensor/wheel_speeds', 'sensor_msgs/msg/JointState', 'stream', GATE, 'passed samples',
          'the gated wheel speeds → wheel controllers'),
    Topic('/sensor/schedule', 'sensor_msgs/msg/TimeReference', 'stream', GATE, 'every T',
          '`sample` or `none` for the period → wheel controllers', True),
    Topic('/sensor/energy', 'diagnostic_msgs/msg/DiagnosticArray', 'stream', GATE, 'every T',
          'stamped; samples, lost samples, sensor energy (J)', True),
    Topic('/wheel_speed_ref', 'sensor_msgs/msg/JointState', 'stream', PLANNER + BRIDGE,
          'each position sample (planner), each command (bridge)',
          'wheel-speed references (velocity, rad/s) → wheel controllers'),
    Topic('/plan', 'nav_msgs/msg/Path', 'latest', (OUTSIDE,), 'at will',
          'a new path → pure_pursuit, followed from the first position sample at or after its stamp'),
    Topic('/path', 'nav_msgs/msg/Path', 'latest', PLANNER, 'at start, on each new path', 'the path followed'),
    Topic('/cmd_vel', 'geometry_msgs/msg/TwistStamped', 'stream', PLANNER + (OUTSIDE,),
          'each position sample (planner, with publish_cmd_vel)',
          'body twist (v m/s, omega rad/s) → cmd_vel_bridge'),
    Topic('/pursuit/lookahead_point', 'geometry_msgs/msg/PointStamped', 'stream', PLANNER,
          'each position sample', 'the carrot'),
    Topic('/pursuit/tracking', 'diagnostic_msgs/msg/DiagnosticArray', 'stream', PLANNER,
          'each position sample', 'stamped; cross-track and heading error (m, rad), progress, remaining '
          'length, '
          'v, omega, mode, goal'),
    *_wheel_topics('voltage_cmd', 'sensor_msgs/msg/JointState',
                   'the command u(k) (effort, V) → diff_drive_sim'),
    *_wheel_topics('controller_state', 'sensor_msgs/msg/JointState',
                   'r, y, u, running and the strategy\'s signals (model output, slow output v)'),
    Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', 'stream', (EVERY_NODE,),
          'every second of stamps', 'counters: rejected NaN/inf, out of order, stale, …'),
    Topic(PUBLISH_COUNTS, 'diagnostic_msgs/msg/DiagnosticArray', 'latest', (EVERY_NODE,),
          'once, when it stops', 'messages the node published per topic, stamped with its last period'),
    Topic(PROGRESS, 'sensor_msgs/msg/TimeReference', 'latest', ('recorder',),
          'every 10 periods (and within 50 ms)',
          'newest period of which the recorder holds every per-period message → diff_drive_sim, runner',
          recorded=False),
    Topic(HELD_REPORTS, 'diagnostic_msgs/msg/DiagnosticStatus', 'latest', ('recorder',), 'as reports arrive',
          'the nodes whose reported messages the recorder holds → each stopping node', recorded=False),
    Topic(RUN_OUTCOME, 'diagnostic_msgs/msg/DiagnosticStatus', 'latest', (), 'once, at the end',
          '`goal`, `duration_limit` or `aborted` (node, exit code, error line), said by the runner'),
)
BY_NAME = {t.name: t for t in TOPICS}
PERIOD_TOPICS = tuple(t.name for t in TOPICS if t.per_period)


def topic(name: str) -> Topic:
    """The table's entry for ``name`` (KeyError for a topic the stack does not have)."""
    return BY_NAME[name]


def publishers(name: str, nodes: set[str]) -> set[str]:
    """Which of the nodes ``nodes`` publish ``name``."""
    pubs = BY_NAME[name].publishers
    return set(nodes) if EVERY_NODE in pubs else set(nodes) & set(pubs)


def markdown_table() -> str:
    """The README's topic table."""
    rows = ['| topic | type | from | what | QoS | when |', '|---|---|---|---|---|---|']
    for t in TOPICS:
        who = 'every node' if EVERY_NODE in t.publishers else ', '.join(t.publishers) or 'runner'
        who = who.replace(OUTSIDE, 'another node (Nav2, teleop, …)')
        kind = t.type.replace('/msg/', '/')
        rows.append(f'| `{t.name}` | {kind} | {who} | {t.what} | {t.qos} | {t.rate} |')
    return '\n'.join(rows)


if __name__ == '__main__':
    print(markdown_table())
