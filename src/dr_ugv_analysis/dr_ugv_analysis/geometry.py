"""Path geometry and energy of a run: cross-track and heading error, exact held-voltage motor energy."""
from __future__ import annotations

import numpy as np

__all__ = ['cross_track', 'motor_energy']

_XTE_BLOCK = 1 << 21  # poses x segments per block of the projection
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
