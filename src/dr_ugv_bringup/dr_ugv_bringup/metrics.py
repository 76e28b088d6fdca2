"""Run figures from a recorded bag alone: path tracking, wheel-speed tracking, sensor and motor energy.

Inputs (topics of docs/architecture.md; times are header stamps, so wall-clock or sim-time recording
give the same figures):

* ``/odom`` nav_msgs/Odometry, ground truth every fast period T: ``header.stamp``, ``pose.pose.position.x/y``,
  ``pose.pose.orientation`` (yaw).
* ``/path`` nav_msgs/Path: the polyline ``poses[i].pose.position.x/y`` (the last message is used).
* ``/joint_states`` sensor_msgs/JointState: true wheel speed ``velocity`` (rad/s), applied voltage
  ``effort`` (V); ``/wheel_currents``: motor current ``effort`` (A); ``/wheel_speed_ref``: references
  ``velocity`` (rad/s), stamped t_k, held between samples. Wheels are matched by name: a joint name
  containing ``left`` / ``right``; messages without names are taken in the order (left, right).
* ``/sensor/schedule`` sensor_msgs/TimeReference: ``source == 'sample'`` counts a position sample.
* ``/sensor/energy`` diagnostic_msgs/DiagnosticStatus, cumulative values: keys ``samples`` and ``energy_J``.
* ``/pursuit/tracking`` DiagnosticStatus: key ``goal_reached`` (``true``/``false``).
* ``/<wheel>/voltage_cmd`` JointState (optional): command u(k) in ``effort`` (V), for the dead-zone and
  saturation times.

DiagnosticStatus has no header: a ``/pursuit/tracking`` status is placed at its ``stamp_s`` value (the
sample time the planner writes into it); other statuses, and tracking statuses without that key, at the
stamp of the last ``/odom`` received before them (the simulator publishes the state at t_k first; the
nodes answer it).

Custom data of the bag (filled by the recorder): ``strategy`` (``fast``, ``IC``, ``MBDR``...), ``N``
(integer, slow/fast period ratio), ``scenario`` (name), and optionally ``dead_zone_V`` and ``saturation_V``
(actuator, V, as in dr_ugv_control.actuator: dead zone when |u| <= dead_zone, saturation when
|u| > saturation) and ``sensor_energy_per_sample_J`` (used only when ``/sensor/energy`` is absent).

Definitions:

* The run goes from the first ``/odom`` stamp to the first ``goal_reached`` true (completion time) or to
  the last ``/odom`` stamp. Every figure uses that window.
* Cross-track error: unsigned distance from each ground-truth position to the nearest point of the path
  polyline (projection on every segment, clipped to its ends); RMS, mean, 95th percentile (linear
  interpolation) and max, m. Heading error: yaw minus the heading of that nearest segment, wrapped to
  (-pi, pi]; RMS and max of its magnitude, rad.
* Wheel-speed error: held reference minus true speed at each ``/joint_states`` stamp from the first
  reference on; RMS and max |.| per wheel, rad/s.
* Motor electrical energy per wheel: the simulator publishes at t_k the voltage held over [t_{k-1}, t_k)
  (``/joint_states`` effort) and the mean armature current over that period (``/wheel_currents``), so
  E = sum_k V_k i_k (t_k - t_{k-1}) over the stamps common to both is exact (no quadrature error), J.
  It is the net energy: regenerated power counts negative.
* Sensor energy: the last ``energy_J`` at or before the end of the window, J; samples: ``sample`` periods
  of ``/sensor/schedule`` in the window (or the last ``samples`` value without a schedule). Total = sensor
  + motor. Only :data:`ENERGY_SERIES_POINTS` evenly spaced ``/sensor/energy`` messages (always including
  that last one) are decoded: enough for the cumulative-energy plot, and the cost does not grow with the run.
* Dead-zone / saturation time per wheel: number of commands in the window in that state times the median
  command period, s (NaN without the actuator custom data or the command topic).

Decoding avoids per-message Python work for the fixed-layout topics: messages of one topic that share
their length and every length, count and string byte of a first message (the template) have their numbers
at the same offsets, which are then read for all of them at once with numpy; other messages are decoded
one by one by the same CDR walker.
"""
from __future__ import annotations

import csv
import math
import os
import re
import struct
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from dr_ugv_ros.interfaces import BY_NAME, WHEELS

from .bag import (
    Bag,
    BagError,
    CorruptBagError,
    IncompleteBagError,
    MissingTopicError,
    RawMessages,
    open_bag,
    read_raw,
)
from .stamps import STAMP_KEY, diagnostic_status
from .verify import needed_topics, verify

__all__ = [
    'RunReport', 'RunSeries', 'Run', 'analyze', 'analyze_bags', 'cross_track', 'motor_energy',
    'compare', 'format_table', 'write_csv', 'report_json', 'decode_topic',
    'ODOM', 'PATH', 'JOINT_STATES', 'WHEEL_CURRENTS', 'WHEEL_SPEED_REF', 'SCHEDULE', 'SENSOR_ENERGY',
    'TRACKING',
]

ODOM, PATH, JOINT_STATES, WHEEL_CURRENTS = '/odom', '/path', '/joint_states', '/wheel_currents'
WHEEL_SPEED_REF, SCHEDULE, SENSOR_ENERGY, TRACKING = (
    '/wheel_speed_ref', '/sensor/schedule', '/sensor/energy', '/pursuit/tracking')
JOINT_STATE, DIAGNOSTIC = 'sensor_msgs/msg/JointState', 'diagnostic_msgs/msg/DiagnosticStatus'
# The types the analysis decodes, from the interface table.
TYPES = {t: BY_NAME[t].type for t in (ODOM, PATH, JOINT_STATES, WHEEL_CURRENTS, WHEEL_SPEED_REF, SCHEDULE,
                                       SENSOR_ENERGY, TRACKING)}
REQUIRED = (ODOM, PATH, JOINT_STATES, WHEEL_CURRENTS, WHEEL_SPEED_REF, TRACKING)
VOLTAGE_CMD = re.compile(r'^/(\w+)/voltage_cmd$')
GOAL_KEY, SAMPLES_KEY, ENERGY_KEY = 'goal_reached', 'samples', 'energy_J'
_TRUE = {'true', '1', 'yes', 'on'}
_XTE_BLOCK = 1 << 21  # poses x segments per block of the projection
ENERGY_SERIES_POINTS = 2000  # /sensor/energy messages decoded: evenly spaced, always the last of the run


# ------------------------------------------------------------------------------------------ CDR decoding


class _Cdr:
    """Walk one little-endian CDR message; record number offsets, labels and structure byte spans."""

    __slots__ = ('d', 'p', 'at', 'labels', 'spans')

    def __init__(self, d: bytes | memoryview) -> None:
        if len(d) < 4 or d[0] != 0 or d[1] != 1:
            raise ValueError('not little-endian plain CDR')
        self.d, self.p = d, 4
        self.at: dict[str, tuple[int, str]] = {}
        self.labels: dict[str, object] = {}
        self.spans: list[tuple[int, int]] = [(0, 2)]

    def _align(self, n: int) -> None:
        self.p += -(self.p - 4) % n

    def count(self) -> int:
        self._align(4)
        (n,) = struct.unpack_from('<I', self.d, self.p)
        self.spans.append((self.p, self.p + 4))
        self.p += 4
        return n

    def string(self) -> str:
        n = self.count()
        if n == 0 or self.p + n > len(self.d):
            raise ValueError('bad CDR string')
        s = bytes(self.d[self.p:self.p + n - 1]).decode('utf-8')
        self.spans.append((self.p, self.p + n))
        self.p += n
        return s

    def num(self, name: str, fmt: str) -> None:
        size = struct.calcsize(fmt)
        self._align(size)
        if self.p + size > len(self.d):
            raise ValueError('CDR message too short')
        self.at[name] = (self.p, fmt)
        self.p += size

    def skip(self, size: int, align: int) -> None:
        self._align(align)
        self.p += size

    def header(self) -> None:
        self.num('sec', '<i')
        self.num('nanosec', '<I')
        self.labels['frame_id'] = self.string()

    def values(self) -> dict[str, float]:
        return {k: struct.unpack_from(fmt, self.d, p)[0] for k, (p, fmt) in self.at.items()}


def _odometry(c: _Cdr) -> None:
    c.header()
    c.labels['child_frame_id'] = c.string()
    for k in ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw'):
        c.num(k, '<d')
    c.skip(36 * 8, 8)
    for k in ('vx', 'vy', 'vz', 'wx', 'wy', 'wz'):
        c.num(k, '<d')
    c.skip(36 * 8, 8)


def _joint_state(c: _Cdr) -> None:
    c.header()
    c.labels['name'] = tuple(c.string() for _ in range(c.count()))
    for arr in ('position', 'velocity', 'effort'):
        for i in range(c.count()):
            c.num(f'{arr}[{i}]', '<d')


def _time_reference(c: _Cdr) -> None:
    c.header()
    c.num('ref_sec', '<i')
    c.num('ref_nanosec', '<I')
    c.labels['source'] = c.string()


def _path(c: _Cdr) -> None:
    c.header()
    for i in range(c.count()):
        c.num(f'sec[{i}]', '<i')
        c.num(f'nanosec[{i}]', '<I')
        c.string()
        for k in ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw'):
            c.num(f'{k}[{i}]', '<d')


WALKERS: dict[str, Callable[[_Cdr], None]] = {
    'nav_msgs/msg/Odometry': _odometry, JOINT_STATE: _joint_state,
    'sensor_msgs/msg/TimeReference': _time_reference, 'nav_msgs/msg/Path': _path,
}


def decode_topic(
    raw: RawMessages, msgtype: str, numbers: Sequence[str], *, vectorize: bool = True, max_templates: int = 8,
) -> tuple[dict[str, np.ndarray], list[dict[str, object]]]:
    """Decode the named numbers (float64 arrays, NaN where absent) and the labels (strings) of each message.

    ``msgtype`` is DiagnosticStatus or one of :data:`WALKERS`. Number names: ``sec``, ``nanosec`` (header
    stamp), Odometry ``x y z qx qy qz qw vx vy vz wx wy wz``, JointState ``position[i]``, ``velocity[i]``,
    ``effort[i]``, TimeReference ``ref_sec``, ``ref_nanosec``, DiagnosticStatus ``level``. Raises ValueError
    or struct.error on a malformed message.
    """
    n = len(raw)
    if msgtype == DIAGNOSTIC:  # string values: always one by one
        labels = [diagnostic_status(raw.message(i)) for i in range(n)]
        return {k: raw.buf[raw.starts + 4].astype(float) for k in numbers if k == 'level'}, labels
    walk = WALKERS[msgtype]
    out = {k: np.full(n, np.nan) for k in numbers}
    labels: list[dict[str, object]] = [{}] * n
    todo = [np.arange(n)]
    if vectorize:
        todo = []
        for length in np.unique(raw.lengths):
            rows = np.flatnonzero(raw.lengths == length)
            for _ in range(max_templates):
                if not len(rows):
                    break
                c = _Cdr(raw.message(int(rows[0])))
                walk(c)
                cols = np.concatenate([np.arange(a, b) for a, b in c.spans])
                first = raw.buf[raw.starts[rows[0]] + cols]
                ok = (raw.buf[raw.starts[rows][:, None] + cols] == first).all(axis=1)
                hit = rows[ok]
                for k in numbers:
                    if k in c.at:
                        pos, fmt = c.at[k]
                        b = raw.buf[(raw.starts[hit] + pos)[:, None] + np.arange(struct.calcsize(fmt))]
                        out[k][hit] = np.ascontiguousarray(b).view(fmt).ravel()
                for i in hit:
                    labels[i] = c.labels
                rows = rows[~ok]
            todo.append(rows)
    for i in np.concatenate(todo):
        c = _Cdr(raw.message(int(i)))
        walk(c)
        vals = c.values()
        for k in numbers:
            if k in vals:
                out[k][i] = vals[k]
        labels[i] = c.labels
    return out, labels


# ------------------------------------------------------------------------------------------- geometry


# Segments whose distances to a pose differ by less than this (m) count as equally near.
_TIE = 1e-6


def cross_track(
    xy: np.ndarray, yaw: np.ndarray, path_xy: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Unsigned distance (m) of each position to the polyline; heading error (rad) vs the nearest segment.

    ``xy`` (n, 2) positions, ``yaw`` (n,) headings, ``path_xy`` (m + 1, 2) polyline with m >= 1 non-zero
    segments. Every pose is projected on every segment (clipped to the segment), in blocks. Where several
    segments are equally near (within ``_TIE``: a leg the path drives twice, in opposite directions, as
    the H does), the heading error is taken against the one whose direction is closest to the robot's.
    """
    a, d = path_xy[:-1], np.diff(path_xy, axis=0)
    keep = (d ** 2).sum(axis=1) > 0
    a, d = a[keep], d[keep]
    if not len(d):
        raise ValueError('path has no segment of non-zero length')
    len2 = (d ** 2).sum(axis=1)
    heading = np.arctan2(d[:, 1], d[:, 0])
    dist = np.empty(len(xy))
    err = np.empty(len(xy))
    step = max(1, _XTE_BLOCK // len(d))
    for s in range(0, len(xy), step):
        p = xy[s:s + step, None, :] - a[None]
        t = np.clip((p * d[None]).sum(axis=2) / len2, 0.0, 1.0)
        r = np.sqrt(((p - t[..., None] * d[None]) ** 2).sum(axis=2))
        e = np.angle(np.exp(1j * (yaw[s:s + step, None] - heading[None])))
        nearest = r.min(axis=1)
        j = np.where(r <= nearest[:, None] + _TIE, np.abs(e), np.inf).argmin(axis=1)
        dist[s:s + step] = nearest
        err[s:s + step] = e[np.arange(len(j)), j]
    return dist, err


def motor_energy(t: np.ndarray, voltage: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Cumulative electrical energy (J): V_k (V) and i_k (A), stamped t_k (s), held over (t_{k-1}, t_k].

    The first value is 0 (nothing is known of the period before the first stamp).
    """
    p = voltage * current
    return np.concatenate([[0.0], np.cumsum(p[1:] * np.diff(t))])


# ----------------------------------------------------------------------------------------------- report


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
    outcome: str | None = None          # goal | duration_limit | aborted (None: not said)
    complete: bool = True               # dr_ugv_bringup.verify found no defect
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
    """Analyse one bag, verified first (dr_ugv_bringup.verify); raises a
    :class:`~dr_ugv_bringup.bag.BagError` subclass (one-line message), an :class:`IncompleteBagError`
    for a bag that is not complete unless ``allow_incomplete`` (the report then lists its defects)."""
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
                if (m := VOLTAGE_CMD.match(t)) and info.msgtype == JOINT_STATE
                for w in WHEELS if w in m.group(1)}
    wanted = [t for t in TYPES if t in bag.topics] + list(commands.values()) + needed_topics(bag)
    raw = read_raw(bag, list(dict.fromkeys(wanted)))
    verdict = verify(bag, raw)
    if not verdict.complete and not allow_incomplete:
        raise IncompleteBagError(bag.path, 'incomplete: ' + '; '.join(verdict.defects))
    for t in REQUIRED:
        if t != TRACKING and not len(raw[t]):
            raise MissingTopicError(bag.path, f'{t} has no messages')
    dec = _Decoder(bag, raw)

    odom, _ = dec(ODOM, ('sec', 'nanosec', 'x', 'y', 'qx', 'qy', 'qz', 'qw'))
    order = np.argsort(_stamp_ns(odom), kind='stable')
    odom = {k: v[order] for k, v in odom.items()}
    odom_ns = _stamp_ns(odom)
    t0 = int(odom_ns[0])
    t_odom = (odom_ns - t0) * 1e-9
    odom_log = raw[ODOM].log_time_ns[order]
    log_order = np.argsort(odom_log, kind='stable')

    def place(log_ns: np.ndarray) -> np.ndarray:
        """Times (s) of header-less messages: stamp of the last /odom received before them."""
        k = np.clip(np.searchsorted(odom_log[log_order], log_ns, side='right') - 1, 0, None)
        return t_odom[log_order][k]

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

    _, track_labels = dec(TRACKING, ())
    goal = np.array([str(lab['values'].get(GOAL_KEY, '')).strip().lower() in _TRUE for lab in track_labels],
                    dtype=bool)
    t_track = place(raw[TRACKING].log_time_ns)
    # The planner writes the sample's stamp into the status (key stamp_s): exact, whatever the arrival order.
    stamp_s = [lab['values'].get(STAMP_KEY) for lab in track_labels]
    if stamp_s and all(v is not None for v in stamp_s):
        t_track = np.array([_float(v) for v in stamp_s]) - t0 * 1e-9
    reached = bool(goal.any())
    t_end = float(t_track[goal].min()) if reached else float(t_odom[-1])
    win = t_odom <= t_end + 1e-9

    xy = np.column_stack([odom['x'], odom['y']])[win]
    yaw = np.arctan2(2 * (odom['qw'] * odom['qz'] + odom['qx'] * odom['qy']),
                     1 - 2 * (odom['qy'] ** 2 + odom['qz'] ** 2))[win]
    xte, head = cross_track(xy, yaw, path_xy)

    js, js_lab = dec(JOINT_STATES, ('sec', 'nanosec', 'velocity[0]', 'velocity[1]', 'effort[0]', 'effort[1]'))
    js_ns = _stamp_ns(js)
    o = np.argsort(js_ns, kind='stable')
    js_ns, t_js = js_ns[o], (js_ns[o] - t0) * 1e-9
    speed = {w: v[o] for w, v in _wheels(js, js_lab, 'velocity').items()}
    volt = {w: v[o] for w, v in _wheels(js, js_lab, 'effort').items()}

    cur, cur_lab = dec(WHEEL_CURRENTS, ('sec', 'nanosec', 'effort[0]', 'effort[1]'))
    amps = _wheels(cur, cur_lab, 'effort')
    common, i_js, i_cur = np.intersect1d(js_ns, _stamp_ns(cur), return_indices=True)
    t_m = (common - t0) * 1e-9
    m_win = t_m <= t_end + 1e-9
    i_js, i_cur, t_m = i_js[m_win], i_cur[m_win], t_m[m_win]
    e_wheel = {w: motor_energy(t_m, volt[w][i_js], amps[w][i_cur]) for w in WHEELS}
    e_motor = e_wheel['left'] + e_wheel['right']

    ref, ref_lab = dec(WHEEL_SPEED_REF, ('sec', 'nanosec', 'velocity[0]', 'velocity[1]'))
    t_ref = (_stamp_ns(ref) - t0) * 1e-9
    o = np.argsort(t_ref, kind='stable')
    t_ref, ref_w = t_ref[o], {w: v[o] for w, v in _wheels(ref, ref_lab, 'velocity').items()}
    k = np.searchsorted(t_ref, t_js + 1e-9, side='right') - 1
    held = {w: np.where(k >= 0, ref_w[w][np.clip(k, 0, None)], np.nan) if len(t_ref)
            else np.full(len(t_js), np.nan) for w in WHEELS}
    s_win = (k >= 0) & (t_js <= t_end + 1e-9)
    ws_err = {w: held[w][s_win] - speed[w][s_win] for w in WHEELS}

    t_sens, e_sens, samples_diag = np.zeros(0), np.zeros(0), np.zeros(0)
    if SENSOR_ENERGY in bag.topics and len(raw[SENSOR_ENERGY]):
        # the gate's cumulative count at the stamp it carries (stamp_s); bags without it: by arrival
        stamped = verdict.stamps.get(SENSOR_ENERGY)
        t_all = (stamped - t0) * 1e-9 if stamped is not None and (stamped >= 0).all() \
            else place(raw[SENSOR_ENERGY].log_time_ns)
        o = np.argsort(t_all, kind='stable')
        last = int(np.searchsorted(t_all[o], t_end + 1e-9, side='right'))
        if last:
            o = o[np.unique(np.linspace(0, last - 1, min(last, ENERGY_SERIES_POINTS)).round().astype(int))]
            _, en_lab = dec(SENSOR_ENERGY, (), subset=o)
            t_sens = t_all[o]
            e_sens = np.array([_float(lab['values'].get(ENERGY_KEY)) for lab in en_lab])
            samples_diag = np.array([_float(lab['values'].get(SAMPLES_KEY)) for lab in en_lab])
    if SCHEDULE in bag.topics:
        sch, sch_lab = dec(SCHEDULE, ('sec', 'nanosec'))
        t_sch = (_stamp_ns(sch) - t0) * 1e-9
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

    dz, sat = _actuator_times(bag, dec, commands, t0, t_end)
    motor_total = float(sum(e[-1] if len(e) else 0.0 for e in e_wheel.values()))
    n_text = bag.custom_data.get('N')
    report = RunReport(
        bag=str(bag.path), strategy=bag.custom_data.get('strategy'),
        N=int(n_text) if n_text is not None and n_text.strip().lstrip('-').isdigit() else None,
        scenario=bag.custom_data.get('scenario'), goal_reached=reached,
        completion_time_s=t_end if reached else None, duration_s=t_end, pose_samples=int(len(xte)),
        xte_rms_m=_rms(xte), xte_mean_abs_m=float(np.mean(xte)), xte_p95_m=float(np.percentile(xte, 95)),
        xte_max_m=float(np.max(xte)), heading_rms_rad=_rms(head), heading_max_rad=float(np.max(np.abs(head))),
        wheel_speed_rms_left_rad_s=_rms(ws_err['left']), wheel_speed_rms_right_rad_s=_rms(ws_err['right']),
        wheel_speed_max_left_rad_s=_maxabs(ws_err['left']),
        wheel_speed_max_right_rad_s=_maxabs(ws_err['right']),
        sensor_samples=samples, sensor_energy_J=sensor_energy,
        motor_energy_left_J=float(e_wheel['left'][-1]) if len(e_wheel['left']) else 0.0,
        motor_energy_right_J=float(e_wheel['right'][-1]) if len(e_wheel['right']) else 0.0,
        motor_energy_J=motor_total, total_energy_J=sensor_energy + motor_total,
        dead_zone_time_left_s=dz['left'], dead_zone_time_right_s=dz['right'],
        saturation_time_left_s=sat['left'], saturation_time_right_s=sat['right'],
        outcome=verdict.outcome, complete=verdict.complete, defects=list(verdict.defects),
    )
    sw, ew = t_js <= t_end + 1e-9, t_sens <= t_end + 1e-9
    series = RunSeries(t_odom[win], xy, path_xy, t_js[sw], {w: v[sw] for w, v in speed.items()},
                       {w: v[sw] for w, v in held.items()}, t_m, e_motor, t_sens[ew], e_sens[ew])
    return Run(report, series)


def _actuator_times(
    bag: Bag, dec: _Decoder, commands: dict[str, str], t0: int, t_end: float,
) -> tuple[dict[str, float], dict[str, float]]:
    """Dead-zone and saturation time (s) per wheel from the voltage commands and the actuator custom data."""
    dz = {w: math.nan for w in WHEELS}
    sat = {w: math.nan for w in WHEELS}
    dead_zone = _float(bag.custom_data.get('dead_zone_V'))
    saturation = _float(bag.custom_data.get('saturation_V'))
    for w, topic in commands.items():
        cmd, _ = dec(topic, ('sec', 'nanosec', 'effort[0]'))
        cmd_ns = _stamp_ns(cmd)
        o = np.argsort(cmd_ns, kind='stable')
        t = (cmd_ns[o] - t0) * 1e-9
        if len(t) < 2:
            continue
        period = float(np.median(np.diff(t)))
        u = np.abs(cmd['effort[0]'][o][t <= t_end + 1e-9])
        if not math.isnan(dead_zone):
            dz[w] = float(np.count_nonzero(u <= dead_zone) * period) if dead_zone > 0 else 0.0
        if not math.isnan(saturation):
            sat[w] = float(np.count_nonzero(u > saturation) * period)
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


# ------------------------------------------------------------------------------------------ comparison

_NOT_COMPARED = {'bag', 'strategy', 'N', 'scenario', 'goal_reached', 'outcome', 'complete', 'defects'}


def _numeric_keys() -> list[str]:
    return [f.name for f in fields(RunReport) if f.name not in _NOT_COMPARED]


def compare(reports: Sequence[RunReport], baseline: int = 0) -> list[dict[str, float | None]]:
    """Relative change (x - x_base) / |x_base| of each numeric figure of each run; None when undefined."""
    base = asdict(reports[baseline])
    out = []
    for r in reports:
        rel: dict[str, float | None] = {}
        for k in _numeric_keys():
            x, x0 = getattr(r, k), base[k]
            ok = x is not None and x0 is not None and math.isfinite(x) and math.isfinite(x0) and x0 != 0
            rel[k] = (x - x0) / abs(x0) if ok else None
        out.append(rel)
    return out


def _fmt(x: object) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)) or x == []:
        return '-'
    if isinstance(x, list):
        return '; '.join(map(str, x))
    if isinstance(x, bool):
        return 'yes' if x else 'no'
    if isinstance(x, float):
        return f'{x:.4g}'
    return str(x)


def _run_label(r: RunReport, base: bool) -> str:
    return Path(r.bag).name + (' (base)' if base else '') + ('' if r.complete else ' INCOMPLETE')


def format_table(reports: Sequence[RunReport], baseline: int = 0) -> str:
    """Runs side by side (one column each), figures as rows, with the relative change against the baseline."""
    rel = compare(reports, baseline)
    heads = ['figure'] + [_run_label(r, i == baseline) for i, r in enumerate(reports)]
    rows = [heads]
    for f in fields(RunReport):
        if f.name == 'bag':
            continue
        row = [f.name]
        for i, r in enumerate(reports):
            cell = _fmt(getattr(r, f.name))
            change = rel[i].get(f.name)
            if i != baseline and change is not None:
                cell += f' ({change:+.1%})'
            row.append(cell)
        rows.append(row)
    widths = [max(len(row[j]) for row in rows) for j in range(len(heads))]
    lines = ['  '.join(c.ljust(widths[j]) if j == 0 else c.rjust(widths[j]) for j, c in enumerate(row))
             for row in rows]
    lines.insert(1, '  '.join('-' * w for w in widths))
    return '\n'.join(lines)


SUMMARY = ('strategy', 'N', 'goal_reached', 'completion_time_s', 'xte_rms_m', 'xte_max_m', 'heading_rms_rad',
           'sensor_samples', 'sensor_energy_J', 'motor_energy_J', 'total_energy_J')
# Figures whose relative change to the baseline the summary shows next to them.
SUMMARY_CHANGES = ('xte_rms_m', 'sensor_energy_J', 'total_energy_J')


def format_summary(reports: Sequence[RunReport], baseline: int = 0) -> str:
    """One row per run with the key figures, relative changes against the baseline in brackets."""
    rel = compare(reports, baseline)
    rows = [['run', *SUMMARY]]
    for i, r in enumerate(reports):
        row = [_run_label(r, i == baseline)]
        for k in SUMMARY:
            cell = _fmt(getattr(r, k))
            if k in SUMMARY_CHANGES and i != baseline and rel[i].get(k) is not None:
                cell += f' ({rel[i][k]:+.0%})'
            row.append(cell)
        rows.append(row)
    widths = [max(len(row[j]) for row in rows) for j in range(len(rows[0]))]
    lines = ['  '.join(c.ljust(widths[j]) if j == 0 else c.rjust(widths[j]) for j, c in enumerate(row))
             for row in rows]
    lines.insert(1, '  '.join('-' * w for w in widths))
    return '\n'.join(lines)


def _plain(x: object) -> object:
    return None if isinstance(x, float) and not math.isfinite(x) else x


def report_json(reports: Sequence[RunReport], baseline: int = 0) -> dict:
    """``{"runs": [{<RunReport fields>, "relative_change": {...}}, ...], "baseline": i}``; NaN -> null."""
    rel = compare(reports, baseline) if reports else []
    runs = []
    for r, rc in zip(reports, rel, strict=True):
        d = {k: _plain(v) for k, v in asdict(r).items()}
        d['relative_change'] = rc
        runs.append(d)
    return {'runs': runs, 'baseline': baseline}


def write_csv(reports: Sequence[RunReport], path: str | os.PathLike[str], baseline: int = 0) -> None:
    """One row per run: every figure, then ``rel_<figure>`` relative changes against the baseline."""
    rel = compare(reports, baseline) if reports else []
    keys = [f.name for f in fields(RunReport)]
    with open(path, 'w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow(keys + [f'rel_{k}' for k in _numeric_keys()])
        for r, rc in zip(reports, rel, strict=True):
            w.writerow([_fmt_csv(getattr(r, k)) for k in keys] + [_fmt_csv(rc[k]) for k in _numeric_keys()])


def _fmt_csv(x: object) -> object:
    if isinstance(x, list):
        return '; '.join(map(str, x))
    return '' if x is None or (isinstance(x, float) and math.isnan(x)) else x
