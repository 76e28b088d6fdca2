"""CDR decoding of the analysed topics: a walker per message type, vectorized over messages that share a
layout (see the package docstring)."""
from __future__ import annotations

import functools
import struct
from collections.abc import Callable, Sequence

import numpy as np

from dr_ugv_bag import RawMessages
from dr_ugv_bag.types import OWN_PACKAGE, typestore

__all__ = ['JOINT_STATE', 'WALKERS', 'decode_topic', 'walker']

JOINT_STATE = 'sensor_msgs/msg/JointState'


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
_NUMBERS = {'float64': '<d', 'float32': '<f', 'int64': '<q', 'uint64': '<Q', 'int32': '<i', 'uint32': '<I',
            'int16': '<h', 'uint16': '<H', 'int8': '<b', 'uint8': '<B', 'byte': '<B', 'bool': '<?'}


@functools.cache
def _numbers_after_header(msgtype: str) -> Callable[[_Cdr], None]:
    """The walker of a stack message (dr_ugv_msgs): a header, then numbers, each named as its field."""
    (_, (_, head)), *fields = typestore().fielddefs[msgtype][1]
    if head != 'std_msgs/msg/Header' or any(kind not in _NUMBERS for _, (_, (kind, _)) in fields):
        raise ValueError(f'{msgtype} is not a header followed by numbers')

    def walk(c: _Cdr) -> None:
        c.header()
        for name, (_, (kind, _)) in fields:
            c.num(name, _NUMBERS[kind])
    return walk


def walker(msgtype: str) -> Callable[[_Cdr], None]:
    """The CDR walker of ``msgtype`` (KeyError: a type the analysis does not read)."""
    if msgtype.startswith(OWN_PACKAGE + '/'):
        return _numbers_after_header(msgtype)
    return WALKERS[msgtype]


def decode_topic(
    raw: RawMessages, msgtype: str, numbers: Sequence[str], *, vectorize: bool = True, max_templates: int = 8,
) -> tuple[dict[str, np.ndarray], list[dict[str, object]]]:
    """Decode the named numbers (float64 arrays, NaN where absent) and the labels (strings) of each message.

    ``msgtype`` is one of :data:`WALKERS` or a dr_ugv_msgs type. Number names: ``sec``, ``nanosec``
    (header stamp), Odometry ``x y z qx qy qz qw vx vy vz wx wy wz``, JointState ``position[i]``,
    ``velocity[i]``, ``effort[i]``, TimeReference ``ref_sec``, ``ref_nanosec``, a dr_ugv_msgs type its field
    names. Raises ValueError or struct.error on a malformed message.
    """
    n = len(raw)
    walk = walker(msgtype)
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
