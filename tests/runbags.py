"""Synthetic dr-ugv run bags for tests and benchmarks, built with rosbags' Jazzy type store (no ROS).

The robot moves along the path at constant speed with a known lateral offset and heading offset; all
topics of docs/architecture.md are written at their real rates (every T, every N-th period, 1 Hz).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from dr_ugv_bag import BagWriter, qos_profile
from dr_ugv_bag.types import typestore
from dr_ugv_ros.interfaces import BY_NAME, PUBLISH_COUNTS, RUN_OUTCOME, WHEELS

TS = typestore()
M = TS.types
SENSOR_QOS = [qos_profile(5)]
RELIABLE = [qos_profile(10)]
LATCHED = [qos_profile(1, durability='transient_local')]
# The recorded topics, named and typed as the interface table has them; the QoS each was offered with.
QOS = {**dict.fromkeys(('/odom', '/joint_states', '/wheel_currents', '/sensor/pose', '/sensor/wheel_speeds'),
                       SENSOR_QOS),
       **dict.fromkeys(('/path', PUBLISH_COUNTS, RUN_OUTCOME), LATCHED), '/tf': [qos_profile(100)]}
NAMES = ('/clock', '/odom', '/tf', '/joint_states', '/wheel_currents', '/sensor/pose', '/sensor/wheel_speeds',
         '/sensor/schedule', '/wheel_speed_ref', *(f'/{w}/voltage_cmd' for w in WHEELS),
         *(f'/{w}/controller_state' for w in WHEELS), '/path', '/pursuit/lookahead_point',
         '/pursuit/tracking', '/sensor/energy', '/diagnostics', PUBLISH_COUNTS, RUN_OUTCOME)
TOPICS = {name: (BY_NAME[name].type, QOS.get(name, RELIABLE)) for name in NAMES}
# One message per period, all from the first period to the last.
PERIOD_TOPICS = ('/clock', '/odom', '/tf', '/joint_states', '/wheel_currents', '/sensor/schedule',
                 *(f'/{w}/voltage_cmd' for w in WHEELS), *(f'/{w}/controller_state' for w in WHEELS),
                 '/sensor/energy')
PUBLISHER = '/synthetic_graph'
JOINTS = ['left_wheel_joint', 'right_wheel_joint']
WHEEL_RADIUS = 0.05  # m


def stamp(t: float):
    ns = round(t * 1e9)
    return M['builtin_interfaces/msg/Time'](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(t: float, frame: str = 'odom'):
    return M['std_msgs/msg/Header'](stamp=stamp(t), frame_id=frame)


def pose(x: float, y: float, yaw: float):
    P, Q = M['geometry_msgs/msg/Point'], M['geometry_msgs/msg/Quaternion']
    return M['geometry_msgs/msg/Pose'](position=P(x=x, y=y, z=0.0),
                                       orientation=Q(x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2)))


def odometry(t: float, x: float, y: float, yaw: float, v: float = 0.0):
    V = M['geometry_msgs/msg/Vector3']
    twist = M['geometry_msgs/msg/Twist'](linear=V(x=v, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=0.0))
    return M['nav_msgs/msg/Odometry'](
        header=header(t), child_frame_id='base_link',
        pose=M['geometry_msgs/msg/PoseWithCovariance'](pose=pose(x, y, yaw), covariance=np.zeros(36)),
        twist=M['geometry_msgs/msg/TwistWithCovariance'](twist=twist, covariance=np.zeros(36)))


def joint_state(t: float, names: Sequence[str], position=(), velocity=(), effort=()):
    return M['sensor_msgs/msg/JointState'](
        header=header(t, ''), name=list(names), position=np.array(position, float),
        velocity=np.array(velocity, float), effort=np.array(effort, float))


def status(name: str, values: dict[str, str]):
    KV = M['diagnostic_msgs/msg/KeyValue']
    return M['diagnostic_msgs/msg/DiagnosticStatus'](
        level=b'\x00'[0], name=name, message='', hardware_id='',
        values=[KV(key=k, value=v) for k, v in values.items()])


def path_msg(t: float, xy: np.ndarray):
    return M['nav_msgs/msg/Path'](header=header(t), poses=[
        M['geometry_msgs/msg/PoseStamped'](header=header(t), pose=pose(float(x), float(y), 0.0))
        for x, y in xy])


def along(path_xy: np.ndarray, s: float) -> tuple[np.ndarray, float]:
    """Point at arc length s (m) on the polyline and the segment heading (rad)."""
    seg = np.diff(path_xy, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    j = int(np.clip(np.searchsorted(cum, s, side='right') - 1, 0, len(seg) - 1))
    u = min((s - cum[j]) / lengths[j], 1.0)
    return path_xy[j] + u * seg[j], float(np.arctan2(seg[j, 1], seg[j, 0]))


def write_run(
    bag: Path, path_xy: np.ndarray, *, duration_s: float, T: float = 0.1, N: int = 5, speed: float = 0.5,
    offset: Callable[[float], float] = lambda t: 0.05 * np.sin(0.3 * t), heading_offset: float = 0.02,
    goal_at_s: float | None = None, voltage: Callable[[float], float] = lambda t: 3.0 + 0.5 * np.sin(t),
    current: Callable[[float], float] = lambda t: 0.4 + 0.1 * np.cos(t),
    custom_data: dict[str, str] | None = None,
    skip: Sequence[str] = (), t0: float = 1000.0, compression: str = 'none', energy_per_sample: float = 0.01,
    recv_delay_ns: int = 1_000_000, lose: Callable[[str, int], bool] = lambda topic, k: False,
    outcome: str | None = None,
) -> int:
    """Write a run bag; return the number of messages. Receive times are stamps + ``recv_delay_ns``.

    The pose at period k is the path point at arc length ``speed`` t plus ``offset(t)`` along the left
    normal, yaw = segment heading + ``heading_offset``; wheels get ``voltage(t)`` (V), ``current(t)`` (A).
    The bag carries the run-integrity record of a dr-ugv run (custom data, one node's /publish_counts, the
    /run_outcome: ``outcome``, default goal or duration_limit); a message for which ``lose(topic, k)`` is
    counted as published but not written, as a recorder that lost it would.
    """
    types = {t: m for t, (m, _) in TOPICS.items()}

    data = {'strategy': 'MBDR', 'N': str(N), 'scenario': 'synthetic', 'dead_zone_V': '0.5',
            'saturation_V': '6', 'period_ns': str(round(T * 1e9)),
            'period_topics': ','.join(t for t in PERIOD_TOPICS if t not in skip), 'publishers': PUBLISHER}
    data.update(custom_data or {})
    rng = np.random.default_rng(1)
    count = 0
    published: dict[str, int] = {}
    with BagWriter(bag, custom_data=data, compression=compression) as w:
        for topic, (_, qos) in TOPICS.items():
            if topic not in skip:
                w.add_topic(topic, types[topic], qos)

        def put(topic: str, t: float, msg) -> None:
            nonlocal count
            if topic in skip:
                return
            published[topic] = published.get(topic, 0) + 1
            if not lose(topic, round((t - t0) / T)):
                w.write(topic, round(t * 1e9) + recv_delay_ns, TS.serialize_cdr(msg, types[topic]))
                count += 1

        put('/path', t0, path_msg(t0, path_xy))
        samples, ref, reached = 0, [0.0, 0.0], False
        for k in range(round(duration_s / T) + 1):
            t = t0 + k * T
            tr = k * T
            p, heading = along(path_xy, speed * tr)
            normal = np.array([-np.sin(heading), np.cos(heading)])
            x, y = p + offset(tr) * normal
            yaw = heading + heading_offset
            omega = speed / WHEEL_RADIUS + rng.normal(0, 0.1, 2)
            put('/clock', t, M['rosgraph_msgs/msg/Clock'](clock=stamp(t)))
            put('/odom', t, odometry(t, float(x), float(y), yaw, speed))
            tf = M['geometry_msgs/msg/TransformStamped'](
                header=header(t), child_frame_id='base_link', transform=M['geometry_msgs/msg/Transform'](
                    translation=M['geometry_msgs/msg/Vector3'](x=float(x), y=float(y), z=0.0),
                    rotation=pose(0, 0, yaw).orientation))
            put('/tf', t, M['tf2_msgs/msg/TFMessage'](transforms=[tf]))
            put('/joint_states', t, joint_state(t, JOINTS, [tr, tr], omega, [voltage(tr)] * 2))
            put('/wheel_currents', t, joint_state(t, JOINTS, (), (), [current(tr)] * 2))
            sample = k % N == 0
            put('/sensor/schedule', t, M['sensor_msgs/msg/TimeReference'](
                header=header(t, ''), time_ref=stamp(t), source='sample' if sample else 'none'))
            if sample:
                samples += 1
                ref = list(speed / WHEEL_RADIUS + rng.normal(0, 0.2, 2))
                put('/sensor/pose', t, M['geometry_msgs/msg/PoseStamped'](
                    header=header(t), pose=pose(x, y, yaw)))
                put('/sensor/wheel_speeds', t, joint_state(t, JOINTS, (), omega))
                put('/wheel_speed_ref', t, joint_state(t, JOINTS, (), ref))
                put('/pursuit/lookahead_point', t, M['geometry_msgs/msg/PointStamped'](
                    header=header(t),
                    point=M['geometry_msgs/msg/Point'](x=float(x) + 0.3, y=float(y), z=0.0)))
                reached = reached or (goal_at_s is not None and tr >= goal_at_s)
                put('/pursuit/tracking', t, M['dr_ugv_msgs/msg/PursuitTracking'](
                    header=header(t), cross_track_error=offset(tr), heading_error=heading_offset,
                    progress=speed * tr, remaining_length=0.0, linear_velocity=speed, angular_velocity=0.0,
                    path_index=0, mode=2 if reached else 0, goal_reached=reached))
            for side in WHEELS:
                joint = header(t, f'{side}_wheel_joint')
                put(f'/{side}/voltage_cmd', t,
                    M['dr_ugv_msgs/msg/WheelCommand'](header=joint, voltage=voltage(tr)))
                r, y, e = (float(v) for v in rng.normal(0, 1, 3))
                put(f'/{side}/controller_state', t, M['dr_ugv_msgs/msg/ControllerState'](
                    header=joint, reference=r, measurement=y, command=voltage(tr), running=True,
                    output_used=y, model_output=np.nan, error=e, slow_output=np.nan))
            put('/sensor/energy', t, M['dr_ugv_msgs/msg/SensorEnergy'](
                header=header(t, ''), samples=samples, lost=0, triggered=samples,
                energy=samples * energy_per_sample))
            if k % round(1 / T) == 0:
                put('/diagnostics', t, M['diagnostic_msgs/msg/DiagnosticArray'](
                    header=header(t, ''), status=[status('sim', {'rejected_nan': '0', 'stale': '0'})]))
        counts = {topic: str(n) for topic, n in published.items()}
        put('/publish_counts', t, M['diagnostic_msgs/msg/DiagnosticArray'](
            header=header(t, ''), status=[status(PUBLISHER, counts)]))
        said = outcome or ('goal' if reached else 'duration_limit')
        error = 'synthetic fault' if said == 'aborted' else ''
        put('/run_outcome', t, status('scenario_runner', {'outcome': said, 'node': '', 'error': error,
                                                          'stamp_s': repr(t)}))
    return count
