"""Polyline paths in the ``odom`` frame: arc length, interpolation, windowed projection, the H path.

A path is a sequence of (x, y) vertices in metres joined by straight segments. Arc length s (m) is
measured from the first vertex. Everything here is pure geometry: no state, no ROS.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from dr_ugv_base.errors import InputError
from dr_ugv_base.limits import MIN_SEGMENT_M, PATH_SIZE_M, POSITION_M, finite_number, within
from dr_ugv_base.yamlio import read_file

__all__ = ['PathFileError', 'Polyline', 'Projection', 'h_path', 'load_path', 'path_from_dict']

# Two candidate points closer than this (m) to the minimum distance count as a tie; the smaller
# arc length wins, so a retraced leg (exactly overlapping) never beats the leg being driven.
_TIE = 1e-9


@dataclass(frozen=True)
class Projection:
    """Nearest point of a path to a query point p.

    point: the nearest point (m); segment: index i of the segment [v_i, v_i+1] it lies on;
    s: its arc length (m); distance: |p - point| (m); cross_track: the signed distance (m),
    positive when p lies to the LEFT of the segment direction (REP-103, z up). On the straight
    extension beyond an end of the path the side is undefined and the sign is +.
    """

    point: np.ndarray
    segment: int
    s: float
    distance: float
    cross_track: float


class Polyline:
    """A 2-D polyline path with cumulative arc length.

    points: (n, 2) vertices (m), n >= 2, finite, consecutive vertices distinct.
    frame_id: the frame the vertices are given in (``odom`` for this stack, REP-105).
    """

    def __init__(self, points: ArrayLike, frame_id: str = 'odom'):
        pts = np.array(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError(f'points must be an (n, 2) array with n >= 2, got shape {pts.shape}')
        if not np.all(np.isfinite(pts)):
            raise ValueError('points must be finite')
        seg = np.diff(pts, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        if (i := short_segment(lengths)) is not None:
            raise ValueError(f'points: zero-length segment at index {i} (shorter than {MIN_SEGMENT_M:g} m)')
        if not frame_id:
            raise ValueError('frame_id must be a non-empty string')
        self._points = pts
        self._seg = seg
        self._seg_len = lengths
        self._cum = np.concatenate(([0.0], np.cumsum(lengths)))
        for a in (self._points, self._seg, self._seg_len, self._cum):
            a.setflags(write=False)
        self.frame_id = frame_id

    @property
    def points(self) -> np.ndarray:
        """(n, 2) vertices (m), read-only."""
        return self._points

    @property
    def cumulative_length(self) -> np.ndarray:
        """Arc length (m) at each vertex; starts at 0, ends at ``length``."""
        return self._cum

    @property
    def length(self) -> float:
        """Total arc length (m)."""
        return float(self._cum[-1])

    @property
    def n_segments(self) -> int:
        return len(self._seg_len)

    def segment_at(self, s: float) -> int:
        """Index of the segment holding arc length s (clamped to [0, length]).

        A vertex belongs to the segment that starts there; the end belongs to the last segment.
        """
        return int(self._segments_at(np.asarray(float(s))))

    def _segments_at(self, s: np.ndarray) -> np.ndarray:
        """:meth:`segment_at` of each arc length of ``s``."""
        return np.minimum(np.maximum(np.searchsorted(self._cum, s, side='right') - 1, 0), self.n_segments - 1)

    def point_at(self, s: float) -> np.ndarray:
        """Point (m) at arc length s, linear interpolation on its segment; s is clamped to the path."""
        return self.points_at(np.array([float(s)]))[0]

    def points_at(self, s: np.ndarray) -> np.ndarray:
        """:meth:`point_at` of each arc length of the array ``s`` (m): shape (len(s), 2)."""
        s = np.minimum(np.maximum(s, 0.0), self.length)
        i = self._segments_at(s)
        t = (s - self._cum[i]) / self._seg_len[i]
        return self._points[i] + t[:, None] * self._seg[i]

    def heading(self, segment: int) -> float:
        """Direction (rad, atan2, from +x toward +y) of segment ``segment``."""
        dx, dy = self._seg[segment]
        return math.atan2(dy, dx)

    def heading_at(self, s: float) -> float:
        """Direction (rad) of the segment holding arc length s."""
        return self.heading(self.segment_at(s))

    def cusps(self) -> np.ndarray:
        """Arc lengths (m) of the interior vertices where the path reverses.

        A cusp is a vertex whose incoming and outgoing segments have a negative dot product (the
        turn there exceeds 90°), as in Nav2 RPP ``findVelocitySignChange``. 90° corners are not cusps.
        """
        dots = np.einsum('ij,ij->i', self._seg[:-1], self._seg[1:])
        return self._cum[1:-1][dots < 0.0]

    def project(self, p: ArrayLike, s_min: float = 0.0, s_max: float | None = None) -> Projection:
        """Nearest point of the part of the path with arc length in [s_min, s_max] to p (m).

        s_max defaults to the path length; the window is clamped to the path. Ties (within 1 nm)
        go to the smaller arc length, so of two legs that overlap the one driven first wins.
        """
        q = np.asarray(p, dtype=float)
        segment, s, foot, dist = self.nearest(q[None], np.array([float(s_min)]),
                                              np.array([self.length if s_max is None else float(s_max)]))
        i, d = int(segment[0]), q - foot[0]
        side = self._seg[i, 0] * d[1] - self._seg[i, 1] * d[0]
        return Projection(point=foot[0], segment=i, s=float(s[0]), distance=float(dist[0]),
                          cross_track=math.copysign(float(dist[0]), side))

    def nearest(self, q: np.ndarray, s_min: np.ndarray, s_max: np.ndarray) \
            -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`project` of each point q[j] (m; q: (n, 2)) on the window [s_min[j], s_max[j]]: the segments,
        arc lengths, feet (n, 2) and distances of the nearest points."""
        lo = np.minimum(np.maximum(s_min, 0.0), self.length)
        hi = np.minimum(np.maximum(s_max, lo), self.length)
        # Per segment, the window as a range of the segment parameter t in [0, 1].
        t_lo = _clip01((lo[:, None] - self._cum[:-1]) / self._seg_len)
        t_hi = _clip01((hi[:, None] - self._cum[:-1]) / self._seg_len)
        inside = (self._cum[1:] >= lo[:, None]) & (self._cum[:-1] <= hi[:, None])
        rel = q[:, None, :] - self._points[None, :-1]
        t = (rel[..., 0] * self._seg[:, 0] + rel[..., 1] * self._seg[:, 1]) / self._seg_len ** 2
        t = np.minimum(np.maximum(t, t_lo), t_hi)
        feet = self._points[None, :-1] + t[..., None] * self._seg[None]
        diff = q[:, None, :] - feet
        dist = np.where(inside, np.hypot(diff[..., 0], diff[..., 1]), np.inf)
        i = np.argmax(dist <= dist.min(axis=1, keepdims=True) + _TIE, axis=1)
        rows = np.arange(len(q))
        return i, self._cum[i] + t[rows, i] * self._seg_len[i], feet[rows, i], dist[rows, i]


def _clip01(x: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(x, 0.0), 1.0)      # np.clip's values, without its overhead


def h_path(width: float = 1.0, height: float = 1.0, origin: tuple[float, float] = (0.0, 0.0),
           frame_id: str = 'odom') -> Polyline:
    """The H-shaped path of the paper (sec. 7, Fig. 23), driven as one continuous polyline.

    The H has two vertical legs ``height`` (m) long, ``width`` (m) apart, joined at mid-height by a
    horizontal crossbar. With the bottom of the left leg at ``origin`` = (x0, y0), h = height,
    w = width, the vertices are, in driving order::

        P0 (x0,     y0)        start, bottom of the left leg, heading +y
        P1 (x0,     y0 + h)    top of the left leg             180° reversal
        P2 (x0,     y0 + h/2)  middle of the left leg          90° turn onto the crossbar
        P3 (x0 + w, y0 + h/2)  middle of the right leg         90° turn up
        P4 (x0 + w, y0 + h)    top of the right leg            180° reversal
        P5 (x0 + w, y0)        bottom of the right leg         180° reversal
        P6 (x0 + w, y0 + h/2)  middle of the right leg         90° turn onto the crossbar
        P7 (x0,     y0 + h/2)  middle of the left leg          90° turn down
        P8 (x0,     y0)        end = start

    Every half leg and the crossbar are driven twice, in opposite directions; the length is
    4h + 2w and the three reversals are the path's cusps.
    """
    for name, value in (('width', width), ('height', height)):
        try:
            ok = within(finite_number(value), PATH_SIZE_M)
        except ValueError:
            ok = False
        if not ok:
            raise ValueError(f'{name} must be a number in [{PATH_SIZE_M[0]:g}, {PATH_SIZE_M[1]:g}] m, got '
                             f'{value!r}')
    x0, y0 = origin
    w, h = float(width), float(height)
    pts = [(0, 0), (0, h), (0, h / 2), (w, h / 2), (w, h), (w, 0), (w, h / 2), (0, h / 2), (0, 0)]
    return Polyline(np.array(pts, dtype=float) + (x0, y0), frame_id)


class PathFileError(InputError):
    """A path file or mapping that cannot be read: its source, the key, the message."""


def _number(value: object, key: str, bounds: tuple[float, float] = POSITION_M) -> float:
    """A coordinate or size of a path, m, in ``bounds`` (a PathFileError naming ``key`` where not)."""
    try:
        number = finite_number(value)
    except ValueError as exc:
        raise PathFileError('', key, str(exc)) from None
    if not within(number, bounds):
        raise PathFileError('', key, f'must be in [{bounds[0]:g}, {bounds[1]:g}] m, got {value!r}')
    return number


def path_from_dict(data: object, source: str = '<dict>') -> Polyline:
    """Build a path from a mapping read from YAML.

    Either ``{frame_id: odom, points: [[x, y], ...]}`` (m) or
    ``{frame_id: odom, h_path: {width: 1.0, height: 1.0, origin: [x0, y0]}}`` (see ``h_path``; every
    generator key is optional). ``frame_id`` defaults to ``odom``. Unknown keys are errors, so that a
    misspelt key is not silently ignored. Raises PathFileError with ``source`` and the key.
    """
    try:
        if not isinstance(data, Mapping):
            raise PathFileError('', '', 'expected a mapping with key points or h_path, got '
                                f'{type(data).__name__}')
        unknown = sorted(set(data) - {'frame_id', 'points', 'h_path'})
        if unknown:
            raise PathFileError('', str(unknown[0]), 'unknown key (allowed: frame_id, points, h_path)')
        frame_id = data.get('frame_id', 'odom')
        if not isinstance(frame_id, str) or not frame_id:
            raise PathFileError('', 'frame_id', f'expected a non-empty string, got {frame_id!r}')
        if ('points' in data) == ('h_path' in data):
            raise PathFileError('', '', "exactly one of the keys 'points' and 'h_path' is required")
        if 'points' in data:
            return Polyline(_points(data['points']), frame_id)
        return _h_path_from_dict(data['h_path'], frame_id)
    except PathFileError as err:
        raise err.moved(source) from None


def _points(raw: object) -> np.ndarray:
    if not isinstance(raw, list) or len(raw) < 2:
        raise PathFileError('', 'points', f'expected a list of at least 2 [x, y] pairs, got {raw!r}')
    pts = []
    for i, pair in enumerate(raw):
        if not isinstance(pair, list) or len(pair) != 2:
            raise PathFileError('', f'points[{i}]', f'expected [x, y], got {pair!r}')
        pts.append([_number(v, f'points[{i}]') for v in pair])
    pts = np.array(pts)
    if (i := short_segment(np.hypot(*np.diff(pts, axis=0).T))) is not None:
        raise PathFileError('', f'points[{i + 1}]', f'repeats the previous point (a segment shorter than '
                                                     f'{MIN_SEGMENT_M:g} m)')
    return pts


def short_segment(lengths: np.ndarray) -> int | None:
    """The index of the first segment shorter than MIN_SEGMENT_M (a repeated point, or one a rounding
    away), or None."""
    short = np.flatnonzero(lengths < MIN_SEGMENT_M)
    return int(short[0]) if short.size else None


def _h_path_from_dict(raw: object, frame_id: str) -> Polyline:
    if not isinstance(raw, Mapping):
        raise PathFileError('', 'h_path', f'expected a mapping of width, height, origin, got {raw!r}')
    unknown = sorted(set(raw) - {'width', 'height', 'origin'})
    if unknown:
        raise PathFileError('', f'h_path.{unknown[0]}', 'unknown key (allowed: width, height, origin)')
    sizes = {}
    for key in ('width', 'height'):
        if key in raw:
            sizes[key] = _number(raw[key], f'h_path.{key}', PATH_SIZE_M)
    origin = raw.get('origin', [0.0, 0.0])
    if not isinstance(origin, list) or len(origin) != 2:
        raise PathFileError('', 'h_path.origin', f'expected [x0, y0], got {origin!r}')
    x0, y0 = (_number(v, 'h_path.origin') for v in origin)
    return h_path(origin=(x0, y0), frame_id=frame_id, **sizes)


def load_path(file: str | Path) -> Polyline:
    """Read a path file (YAML, safe loader; see ``path_from_dict`` for the two forms)."""
    return path_from_dict(read_file(file, PathFileError, 'path file'), str(file))
