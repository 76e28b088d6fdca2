"""The figures of one run from its bag alone, verified first (definitions: the package docstring)."""
from __future__ import annotations

import math
import os
import re
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from dr_ugv_analysis.cdr import _Cdr, _path, decode_topic
from dr_ugv_analysis.geometry import cross_track, motor_energy
from dr_ugv_bag import (
    Bag,
    BagError,
    CorruptBagError,
    IncompleteBagError,
    MissingTopicError,
    RawMessages,
    open_bag,
    read_raw,
)
from dr_ugv_bag.stamps import stamps_ns
from dr_ugv_bag.verify import Verdict, needed_topics, verify
from dr_ugv_control.actuator import in_dead_zone, saturated
from dr_ugv_ros.interfaces import BY_NAME, WHEELS

__all__ = ['RunReport', 'RunSeries', 'Run', 'analyze', 'analyze_bags', 'ODOM', 'PATH', 'JOINT_STATES',
           'WHEEL_CURRENTS', 'WHEEL_SPEED_REF', 'SCHEDULE', 'SENSOR_ENERGY', 'TRACKING', 'TYPES']

ODOM, PATH, JOINT_STATES, WHEEL_CURRENTS = '/odom', '/path', '/joint_states', '/wheel_currents'
WHEEL_SPEED_REF, SCHEDULE, SENSOR_ENERGY, TRACKING = (
    '/wheel_speed_ref', '/sensor/schedule', '/sensor/energy', '/pursuit/tracking')
WHEEL_ODOMETRY = '/wheel_odometry/odom'     # optional: bags before the wheel odometry have none
# The types the analysis decodes, from the interface table.
TYPES = {t: BY_NAME[t].type for t in (ODOM, PATH, JOINT_STATES, WHEEL_CURRENTS, WHEEL_SPEED_REF, SCHEDULE,
                                       SENSOR_ENERGY, TRACKING, WHEEL_ODOMETRY)}
REQUIRED = (ODOM, PATH, JOINT_STATES, WHEEL_CURRENTS, WHEEL_SPEED_REF, TRACKING)
VOLTAGE_CMD = re.compile(r'^/(\w+)/voltage_cmd$')
ENERGY_SERIES_POINTS = 2000  # /sensor/energy messages decoded: evenly spaced, always the last of the run


@dataclass
class RunReport:
    """Figures of one run (see the module docstring for definitions and units)."""

    bag: str
    strategy: str | None
    N: int | None
    scenario: str | None
    goal_reached: bool
    completion_time_s: float | None
    duration_s: float
    pose_samples: int
    xte_rms_m: float
    xte_mean_abs_m: float
    xte_p95_m: float
    xte_max_m: float
    heading_rms_rad: float
    heading_max_rad: float
    wheel_speed_rms_left_rad_s: float
    wheel_speed_rms_right_rad_s: float
    wheel_speed_max_left_rad_s: float
    wheel_speed_max_right_rad_s: float
    sensor_samples: int
    sensor_energy_J: float
    motor_energy_left_J: float
    motor_energy_right_J: float
    motor_energy_J: float
    total_energy_J: float
    dead_zone_time_left_s: float
    dead_zone_time_right_s: float
    saturation_time_left_s: float
    saturation_time_right_s: float
    odometry_drift_m: float = math.nan      # the wheel odometry from the ground truth at the end (m)
    odometry_drift_max_m: float = math.nan  # and at most over the run (NaN: no /wheel_odometry/odom)
    outcome: str | None = None          # goal | duration_limit | aborted (None: not said)
    complete: bool = True               # dr_ugv_bag.verify found no defect
    defects: list[str] = field(default_factory=list)


@dataclass
class RunSeries:
    """Time series of a run for plots; times in s from the first ``/odom`` stamp."""

    t_pose: np.ndarray
    xy: np.ndarray
    path_xy: np.ndarray
    t_wheel: np.ndarray
    speed: dict[str, np.ndarray]
    speed_ref: dict[str, np.ndarray]
    t_motor: np.ndarray
    motor_energy: np.ndarray
    t_sensor: np.ndarray
    sensor_energy: np.ndarray


@dataclass
class Run:
    """A run's report and its series."""

    report: RunReport
    series: RunSeries = field(repr=False)


def _stamp_ns(v: dict[str, np.ndarray]) -> np.ndarray:
    return v['sec'].astype(np.int64) * 1_000_000_000 + v['nanosec'].astype(np.int64)


def _wheels(values: dict[str, np.ndarray], labels: list[dict], arr: str) -> dict[str, np.ndarray]:
    """Per wheel (left, right) the ``arr`` element of each JointState, matched by joint name."""
    n = len(labels)
    out = {w: np.full(n, np.nan) for w in WHEELS}
    names = np.array([hash(lab.get('name', ())) for lab in labels], dtype=np.int64)
    for h in np.unique(names):
        rows = np.flatnonzero(names == h)
        joint_names = labels[int(rows[0])].get('name', ())
        for i, w in enumerate(WHEELS):
            j = next((k for k, nm in enumerate(joint_names) if w in nm), None) if joint_names else i
            if j is not None and f'{arr}[{j}]' in values:
                out[w][rows] = values[f'{arr}[{j}]'][rows]
    return out


class _Decoder:
    """Decodes the topics of one bag, turning decode failures into a one-line CorruptBagError."""

    def __init__(self, bag: Bag, raw: dict[str, RawMessages]) -> None:
        self.bag, self.raw = bag, raw

    def __call__(
        self, topic: str, numbers: Sequence[str], subset: np.ndarray | None = None,
    ) -> tuple[dict[str, np.ndarray], list]:
        """Decode ``numbers`` of the topic's messages (or of the messages at the ``subset`` indexes)."""
        raw = self.raw[topic] if subset is None else self.raw[topic].take(subset)
        try:
            return decode_topic(raw, self.bag.topics[topic].msgtype, numbers)
        except (ValueError, struct.error, UnicodeDecodeError) as exc:
            raise CorruptBagError(self.bag.path, f'{topic}: cannot decode a message ({exc})') from None


def _last_at(t: np.ndarray, v: np.ndarray, t_end: float) -> float:
    """The last value of v at a time <= t_end (0 if none)."""
    k = np.searchsorted(t, t_end, side='right') - 1
    return float(v[k]) if k >= 0 else 0.0


def _float(text: object) -> float:
    try:
        return float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def analyze(path: str | os.PathLike[str], allow_incomplete: bool = False) -> Run:
    """Analyse one bag, verified first (dr_ugv_bag.verify); raises a
    :class:`~dr_ugv_bag.BagError` subclass (one-line message), an :class:`IncompleteBagError`
    for a bag that is not complete unless ``allow_incomplete`` (the report then lists its defects)."""
    bag, raw, verdict, commands = _read_verified(path, allow_incomplete)
    dec = _Decoder(bag, raw)
    poses = _Poses(dec, raw)
    path_xy = _path_xy(bag, raw)
    t_end, reached = _end_of_run(dec, raw, poses)
    win = poses.t <= t_end + 1e-9
    xy = poses.xy[win]
    xte, head = cross_track(xy, poses.yaw[win], path_xy)
    wheels = _Wheels(dec, poses.t0, t_end)
    t_sens, e_sens, samples, sensor_energy = _sensor(bag, raw, verdict, dec, poses, t_end)
    dz, sat = _actuator_times(bag, dec, commands, poses.t0, t_end)
    e_wheel = wheels.energy
    motor_total = float(sum(e[-1] if len(e) else 0.0 for e in e_wheel.values()))
    n_text = bag.custom_data.get('N')
    report = RunReport(
        bag=str(bag.path), strategy=bag.custom_data.get('strategy'),
        N=int(n_text) if n_text is not None and n_text.strip().lstrip('-').isdigit() else None,
        scenario=bag.custom_data.get('scenario'), goal_reached=reached,
        completion_time_s=t_end if reached else None, duration_s=t_end, pose_samples=int(len(xte)),
        xte_rms_m=_rms(xte), xte_mean_abs_m=float(np.mean(xte)), xte_p95_m=float(np.percentile(xte, 95)),
        xte_max_m=float(np.max(xte)), heading_rms_rad=_rms(head), heading_max_rad=float(np.max(np.abs(head))),
        wheel_speed_rms_left_rad_s=_rms(wheels.error['left']),
        wheel_speed_rms_right_rad_s=_rms(wheels.error['right']),
        wheel_speed_max_left_rad_s=_maxabs(wheels.error['left']),
        wheel_speed_max_right_rad_s=_maxabs(wheels.error['right']),
        sensor_samples=samples, sensor_energy_J=sensor_energy,
        motor_energy_left_J=float(e_wheel['left'][-1]) if len(e_wheel['left']) else 0.0,
        motor_energy_right_J=float(e_wheel['right'][-1]) if len(e_wheel['right']) else 0.0,
        motor_energy_J=motor_total, total_energy_J=sensor_energy + motor_total,
        dead_zone_time_left_s=dz['left'], dead_zone_time_right_s=dz['right'],
        saturation_time_left_s=sat['left'], saturation_time_right_s=sat['right'],
        **dict(zip(('odometry_drift_m', 'odometry_drift_max_m'), _odometry_drift(dec, raw, poses, t_end),
                   strict=True)),
        outcome=verdict.outcome, complete=verdict.complete, defects=list(verdict.defects),
    )
    sw, ew = wheels.t <= t_end + 1e-9, t_sens <= t_end + 1e-9
    series = RunSeries(poses.t[win], xy, path_xy, wheels.t[sw], {w: v[sw] for w, v in wheels.speed.items()},
                       {w: v[sw] for w, v in wheels.held.items()}, wheels.t_energy,
                       e_wheel['left'] + e_wheel['right'], t_sens[ew], e_sens[ew])
    return Run(report, series)


def _read_verified(path: str | os.PathLike[str], allow_incomplete: bool) \
        -> tuple[Bag, dict[str, RawMessages], Verdict, dict[str, str]]:
    """The bag, the raw messages of every topic the analysis and the verification read, the verdict, and the
    voltage-command topic of each wheel."""
    bag = open_bag(path)
    missing = [t for t in REQUIRED if t not in bag.topics]
    if SCHEDULE not in bag.topics and SENSOR_ENERGY not in bag.topics:
        missing.append(f'{SCHEDULE} or {SENSOR_ENERGY}')
    if missing:
        raise MissingTopicError(bag.path, f'missing topic {", ".join(missing)}')
    for t, info in bag.topics.items():
        if t in TYPES and info.msgtype != TYPES[t]:
            raise MissingTopicError(bag.path, f'{t} has type {info.msgtype}, expected {TYPES[t]}')
    commands = {w: t for t, info in bag.topics.items()
                if (m := VOLTAGE_CMD.match(t)) and info.msgtype == BY_NAME['/left/voltage_cmd'].type
                for w in WHEELS if w in m.group(1)}
    wanted = [t for t in TYPES if t in bag.topics] + list(commands.values()) + needed_topics(bag)
    raw = read_raw(bag, list(dict.fromkeys(wanted)))
    verdict = verify(bag, raw)
    if not verdict.complete and not allow_incomplete:
        raise IncompleteBagError(bag.path, 'incomplete: ' + '; '.join(verdict.defects))
    for t in REQUIRED:
        if t != TRACKING and not len(raw[t]):
            raise MissingTopicError(bag.path, f'{t} has no messages')
    return bag, raw, verdict, commands


class _Poses:
    """The ground truth (or another nav_msgs/Odometry topic): positions and yaw at each stamp ``ns``, times t
    (s) from the first stamp t0 (ns)."""

    def __init__(self, dec: _Decoder, raw: dict[str, RawMessages], topic: str = ODOM):
        odom, _ = dec(topic, ('sec', 'nanosec', 'x', 'y', 'qx', 'qy', 'qz', 'qw'))
        order = np.argsort(_stamp_ns(odom), kind='stable')
        odom = {k: v[order] for k, v in odom.items()}
        self.ns = odom_ns = _stamp_ns(odom)
        self.t0 = int(odom_ns[0])
        self.t = (odom_ns - self.t0) * 1e-9
        self.xy = np.column_stack([odom['x'], odom['y']])
        self.yaw = np.arctan2(2 * (odom['qw'] * odom['qz'] + odom['qx'] * odom['qy']),
                              1 - 2 * (odom['qy'] ** 2 + odom['qz'] ** 2))


def _odometry_drift(dec: _Decoder, raw: dict[str, RawMessages], poses: _Poses, t_end: float) \
        -> tuple[float, float]:
    """The wheel odometry's distance (m) from the ground truth at the stamps both have within the run: at the
    last of them and at most; NaN without /wheel_odometry/odom."""
    if not len(raw.get(WHEEL_ODOMETRY, ())):
        return math.nan, math.nan
    odometry = _Poses(dec, raw, WHEEL_ODOMETRY)
    both, truth, odo = np.intersect1d(poses.ns[poses.t <= t_end + 1e-9], odometry.ns, return_indices=True)
    if not len(both):
        return math.nan, math.nan
    gap = np.hypot(*(poses.xy[truth] - odometry.xy[odo]).T)
    return float(gap[-1]), float(gap.max())


def _path_xy(bag: Bag, raw: dict[str, RawMessages]) -> np.ndarray:
    """The polyline of the last /path message, (n, 2)."""
    path_raw = raw[PATH]
    c = _Cdr(path_raw.message(len(path_raw) - 1))
    try:
        _path(c)
    except (ValueError, struct.error, UnicodeDecodeError) as exc:
        raise CorruptBagError(bag.path, f'{PATH}: cannot decode ({exc})') from None
    pv = c.values()
    n_path = sum(1 for k in pv if k.startswith('x['))
    path_xy = np.array([[pv[f'x[{i}]'], pv[f'y[{i}]']] for i in range(n_path)]).reshape(-1, 2)
    if len(path_xy) < 2 or not np.any(np.diff(path_xy, axis=0)):
        raise MissingTopicError(bag.path, f'{PATH} has fewer than 2 distinct points')
    return path_xy


def _stamps(bag: Bag, raw: dict[str, RawMessages], topic: str) -> np.ndarray:
    """The header stamps (ns) of every message of ``topic``; CorruptBagError if one has none."""
    r = raw[topic]
    stamps = stamps_ns(r.buf, r.starts, r.lengths, bag.topics[topic].msgtype)
    if not (stamps >= 0).all():
        raise CorruptBagError(bag.path, f'{topic}: a message without a readable stamp')
    return stamps


def _end_of_run(dec: _Decoder, raw: dict[str, RawMessages], poses: _Poses) -> tuple[float, bool]:
    """The end of the window (s): the first goal_reached, else the last /odom stamp; and whether reached."""
    goal = dec(TRACKING, ('goal_reached',))[0]['goal_reached'] == 1
    # the feedback's stamp is the sample's: exact, whatever the arrival order
    t_track = (_stamps(dec.bag, raw, TRACKING) - poses.t0) * 1e-9
    reached = bool(goal.any())
    return (float(t_track[goal].min()) if reached else float(poses.t[-1])), reached


class _Wheels:
    """Wheel speeds and voltages (/joint_states), currents, the cumulative motor energy per wheel and the
    held references and their tracking error in the window."""

    def __init__(self, dec: _Decoder, t0: int, t_end: float):
        js, js_lab = dec(JOINT_STATES, ('sec', 'nanosec', 'velocity[0]', 'velocity[1]', 'effort[0]',
                                        'effort[1]'))
        js_ns = _stamp_ns(js)
        o = np.argsort(js_ns, kind='stable')
        js_ns, self.t = js_ns[o], (js_ns[o] - t0) * 1e-9
        self.speed = {w: v[o] for w, v in _wheels(js, js_lab, 'velocity').items()}
        volt = {w: v[o] for w, v in _wheels(js, js_lab, 'effort').items()}

        cur, cur_lab = dec(WHEEL_CURRENTS, ('sec', 'nanosec', 'effort[0]', 'effort[1]'))
        amps = _wheels(cur, cur_lab, 'effort')
        common, i_js, i_cur = np.intersect1d(js_ns, _stamp_ns(cur), return_indices=True)
        t_m = (common - t0) * 1e-9
        m_win = t_m <= t_end + 1e-9
        i_js, i_cur, self.t_energy = i_js[m_win], i_cur[m_win], t_m[m_win]
        self.energy = {w: motor_energy(self.t_energy, volt[w][i_js], amps[w][i_cur]) for w in WHEELS}

        ref, ref_lab = dec(WHEEL_SPEED_REF, ('sec', 'nanosec', 'velocity[0]', 'velocity[1]'))
        t_ref = (_stamp_ns(ref) - t0) * 1e-9
        o = np.argsort(t_ref, kind='stable')
        t_ref, ref_w = t_ref[o], {w: v[o] for w, v in _wheels(ref, ref_lab, 'velocity').items()}
        k = np.searchsorted(t_ref, self.t + 1e-9, side='right') - 1
        self.held = {w: np.where(k >= 0, ref_w[w][np.clip(k, 0, None)], np.nan) if len(t_ref)
                     else np.full(len(self.t), np.nan) for w in WHEELS}
        s_win = (k >= 0) & (self.t <= t_end + 1e-9)
        self.error = {w: self.held[w][s_win] - self.speed[w][s_win] for w in WHEELS}


def _sensor(bag: Bag, raw: dict[str, RawMessages], verdict: Verdict, dec: _Decoder, poses: _Poses,
            t_end: float) -> tuple[np.ndarray, np.ndarray, int, float]:
    """The sensor's cumulative energy series (times s, J), its samples and its energy at the end."""
    t_sens, e_sens, samples_diag = np.zeros(0), np.zeros(0), np.zeros(0)
    if SENSOR_ENERGY in bag.topics and len(raw[SENSOR_ENERGY]):
        # the gate's cumulative count at the stamp it carries
        stamped = verdict.stamps.get(SENSOR_ENERGY)
        t_all = ((stamped if stamped is not None else _stamps(bag, raw, SENSOR_ENERGY)) - poses.t0) * 1e-9
        o = np.argsort(t_all, kind='stable')
        last = int(np.searchsorted(t_all[o], t_end + 1e-9, side='right'))
        if last:
            o = o[np.unique(np.linspace(0, last - 1, min(last, ENERGY_SERIES_POINTS)).round().astype(int))]
            energy, _ = dec(SENSOR_ENERGY, ('energy', 'samples'), subset=o)
            t_sens, e_sens, samples_diag = t_all[o], energy['energy'], energy['samples']
    if SCHEDULE in bag.topics:
        sch, sch_lab = dec(SCHEDULE, ('sec', 'nanosec'))
        t_sch = (_stamp_ns(sch) - poses.t0) * 1e-9
        is_sample = np.array([lab.get('source') == 'sample' for lab in sch_lab], dtype=bool)
        samples = int(np.count_nonzero(is_sample & (t_sch <= t_end + 1e-9)))
    else:
        samples = int(_last_at(t_sens, samples_diag, t_end + 1e-9))
    if len(t_sens):
        sensor_energy = _last_at(t_sens, e_sens, t_end + 1e-9)
    elif 'sensor_energy_per_sample_J' in bag.custom_data:
        sensor_energy = samples * _float(bag.custom_data['sensor_energy_per_sample_J'])
    else:
        raise MissingTopicError(bag.path, f'missing topic {SENSOR_ENERGY} (no sensor_energy_per_sample_J)')
    return t_sens, e_sens, samples, sensor_energy


def _actuator_times(
    bag: Bag, dec: _Decoder, commands: dict[str, str], t0: int, t_end: float,
) -> tuple[dict[str, float], dict[str, float]]:
    """Dead-zone and saturation time (s) per wheel from the voltage commands and the actuator custom data."""
    dz = {w: math.nan for w in WHEELS}
    sat = {w: math.nan for w in WHEELS}
    dead_zone = _float(bag.custom_data.get('dead_zone_V'))
    saturation = _float(bag.custom_data.get('saturation_V'))
    for w, topic in commands.items():
        cmd, _ = dec(topic, ('sec', 'nanosec', 'voltage'))
        cmd_ns = _stamp_ns(cmd)
        o = np.argsort(cmd_ns, kind='stable')
        t = (cmd_ns[o] - t0) * 1e-9
        if len(t) < 2:
            continue
        # in integer ns, exact: a float t's differences round differently with the run's length, and a run
        # a period longer gave another last digit (a loaded machine's run stops a period later, say)
        period = float(np.median(np.diff(cmd_ns[o]))) * 1e-9
        u = cmd['voltage'][o][t <= t_end + 1e-9]
        if not math.isnan(dead_zone):
            dz[w] = float(np.count_nonzero(in_dead_zone(u, dead_zone)) * period)
        if not math.isnan(saturation):
            sat[w] = float(np.count_nonzero(saturated(u, saturation)) * period)
    return dz, sat


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x ** 2))) if len(x) else math.nan


def _maxabs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if len(x) else math.nan


def analyze_bags(paths: Iterable[str | os.PathLike[str]], allow_incomplete: bool = False) \
        -> tuple[list[Run], list[BagError]]:
    """Analyse each bag; a bad bag goes to the error list (its one-line message) and the others go on."""
    runs, errors = [], []
    for p in paths:
        try:
            runs.append(analyze(p, allow_incomplete))
        except BagError as exc:
            errors.append(exc)
    return runs, errors
