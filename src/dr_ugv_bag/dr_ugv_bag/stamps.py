"""The stamp of a raw CDR message: the simulated (or wall) time of the period it belongs to, in ns.

Used by the recorder (a lockstep bag's log and publish times are these stamps, so that any player or
viewer orders the run as it happened) and by the bag verification (every period on every per-period
topic). No ROS import: the message layout comes from rosbags' Jazzy type store.

Where the stamp is:
* a message whose first field is ``std_msgs/Header`` or ``builtin_interfaces/Time`` (``rosgraph_msgs/Clock``):
  the 8 bytes after the 4-byte CDR encapsulation header;
* ``tf2_msgs/TFMessage``: the header of its first transform;
* ``diagnostic_msgs/DiagnosticStatus`` (no header): its ``stamp_s`` value, as the gate and the planner wrote
  before their feedback became a stamped DiagnosticArray (older bags).
Any other message, or one without such a value: None.
"""
from __future__ import annotations

import functools
import struct

import numpy as np

from dr_ugv_bag.types import typestore

__all__ = ['STAMP_KEY', 'stamp_ns', 'stamps_ns', 'cdr_string', 'diagnostic_status',
           'status_value', 'has_leading_stamp']

STAMP_KEY = 'stamp_s'
DIAGNOSTIC_STATUS = 'diagnostic_msgs/msg/DiagnosticStatus'
TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
_TIME_TYPES = ('std_msgs/msg/Header', 'builtin_interfaces/msg/Time')


@functools.cache
def has_leading_stamp(msgtype: str) -> bool:
    """The message's first field is a Header or a Time, so its stamp is at bytes 4..12 of its CDR."""
    defs = typestore().fielddefs.get(msgtype)
    if not defs or not defs[1]:
        return False
    _, (_, ref) = defs[1][0]
    return ref in _TIME_TYPES


def cdr_string(d: bytes | memoryview, p: int) -> tuple[int, str]:
    """(end, text) of the CDR string at the 4-aligned position after ``p``."""
    p += -(p - 4) % 4
    (n,) = struct.unpack_from('<I', d, p)
    if n == 0 or p + 4 + n > len(d):
        raise ValueError('bad CDR string')
    return p + 4 + n, bytes(d[p + 4:p + 3 + n]).decode('utf-8')


def _status_values(d: bytes | memoryview, at: int = 4) -> tuple[tuple[str, str, str], int, int]:
    """The (name, message, hardware_id) of the CDR DiagnosticStatus at offset ``at`` (4: a message of its
    own), the offset of its values and their count."""
    if len(d) < 4 or d[0] != 0 or d[1] != 1:
        raise ValueError('not little-endian plain CDR')
    p, name = cdr_string(d, at + 1)
    p, message = cdr_string(d, p)
    p, hardware_id = cdr_string(d, p)
    p += -(p - 4) % 4
    (n,) = struct.unpack_from('<I', d, p)
    return (name, message, hardware_id), p + 4, n


def diagnostic_status(d: bytes | memoryview, at: int = 4) -> dict[str, object]:
    """The strings of a CDR DiagnosticStatus (at offset ``at``): ``name``,
    ``message``, ``hardware_id``, ``values`` (a dict).

    Raises ValueError or struct.error on a malformed message."""
    (name, message, hardware_id), p, n = _status_values(d, at)
    values = {}
    for _ in range(n):
        p, key = cdr_string(d, p)
        p, values[key] = cdr_string(d, p)
    return {'name': name, 'message': message, 'hardware_id': hardware_id, 'values': values}


def status_value(d: bytes | memoryview, key: str) -> str | None:
    """The value of ``key`` in a CDR DiagnosticStatus, read no further than that key (None: absent)."""
    _, p, n = _status_values(d)
    for _ in range(n):
        p, k = cdr_string(d, p)
        p, value = cdr_string(d, p)
        if k == key:
            return value
    return None


def _seconds_to_ns(text: object) -> int | None:
    try:
        s = float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return round(s * 1e9) if np.isfinite(s) else None


def stamp_ns(msgtype: str, data: bytes | memoryview) -> int | None:
    """The stamp (ns) of one raw CDR message of type ``pkg/msg/Type``, or None (see the module doc)."""
    try:
        if has_leading_stamp(msgtype):
            sec, nsec = struct.unpack_from('<iI', data, 4)
            return sec * 1_000_000_000 + nsec
        if msgtype == TF_MESSAGE:
            (count,) = struct.unpack_from('<I', data, 4)
            if count:
                sec, nsec = struct.unpack_from('<iI', data, 8)
                return sec * 1_000_000_000 + nsec
            return None
        if msgtype == DIAGNOSTIC_STATUS:
            return _seconds_to_ns(status_value(data, STAMP_KEY))
    except (ValueError, struct.error, UnicodeDecodeError):
        return None
    return None


def stamps_ns(buf: np.ndarray, starts: np.ndarray, lengths: np.ndarray, msgtype: str) -> np.ndarray:
    """The stamps (int64 ns; -1 where there is none) of many messages in one buffer (bag.RawMessages)."""
    n = len(starts)
    if has_leading_stamp(msgtype):
        out = np.full(n, -1, np.int64)
        ok = lengths >= 12
        idx = starts[ok][:, None] + np.arange(4, 12)
        b = np.ascontiguousarray(buf[idx])
        sec = b[:, :4].copy().view('<i4').ravel().astype(np.int64)
        nsec = b[:, 4:].copy().view('<u4').ravel().astype(np.int64)
        out[ok] = sec * 1_000_000_000 + nsec
        return out
    mv = memoryview(buf)
    stamps = (stamp_ns(msgtype, mv[int(s):int(s) + int(m)]) for s, m in zip(starts, lengths, strict=True))
    return np.array([-1 if s is None else s for s in stamps], np.int64)
