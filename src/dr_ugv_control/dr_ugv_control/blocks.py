"""Stateful discrete-time SISO blocks, in numpy alone.

A :class:`DiscreteTF` is a discrete transfer function as plain coefficients; a :class:`DiscreteBlock` is its
run-time form: it keeps the state x(k) and advances it one sample per :meth:`DiscreteBlock.step`. The same
object runs in the offline simulator, in the ROS nodes and in the tests. Neither imports python-control, so
that a node that is handed its coefficients starts without it (the synthesis, :mod:`.synthesis`, makes them).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ['DiscreteTF', 'DiscreteBlock', 'DiscreteBlocks']


@dataclass(frozen=True)
class DiscreteTF:
    """num(z) / den(z), coefficients in descending powers of z, den monic, at the period dt (s)."""

    num: tuple[float, ...]
    den: tuple[float, ...]
    dt: float

    def __post_init__(self):
        num = tuple(float(c) for c in np.atleast_1d(self.num))
        den = tuple(float(c) for c in np.atleast_1d(self.den))
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f'a discrete transfer function needs a period dt > 0, got {self.dt!r}')
        if not den or den[0] == 0 or not all(map(math.isfinite, num + den)):
            raise ValueError('a discrete transfer function needs finite coefficients and den[0] != 0')
        if len(num) > len(den):
            raise ValueError(f'improper transfer function: {len(num)} numerator and {len(den)} denominator '
                             'coefficients')
        object.__setattr__(self, 'num', tuple(c / den[0] for c in num))
        object.__setattr__(self, 'den', tuple(c / den[0] for c in den))
        object.__setattr__(self, 'dt', float(self.dt))

    def as_dict(self) -> dict[str, list[float] | float]:
        return {'num': list(self.num), 'den': list(self.den), 'dt': self.dt}


class DiscreteBlocks:
    """One discrete transfer function per run (None: unused there), each with its state, stepped together:
    x(k+1) = A x(k) + B u(k), y(k) = C x(k) + D u(k) in the controllable canonical form (the realization
    scipy's tf2ss gives). Runs are grouped by order and stepped with stacked matmuls (an einsum or a padded
    order would sum the products in another order, and round otherwise). :class:`DiscreteBlock` is one
    run's."""

    def __init__(self, tfs: Sequence[DiscreteTF | None]):
        self.B = len(tfs)
        orders = [len(tf.den) - 1 if tf is not None else -1 for tf in tfs]
        self.groups = []                 # (runs, A, C, D, x) per order
        for n in sorted(set(orders) - {-1}):
            idx = np.array([b for b, o in enumerate(orders) if o == n])
            A, C, D = np.zeros((len(idx), n, n)), np.zeros((len(idx), 1, n)), np.zeros(len(idx))
            for g, b in enumerate(idx):
                tf = tfs[b]
                den, num = np.asarray(tf.den), np.r_[np.zeros(len(tf.den) - len(tf.num)), tf.num]
                A[g] = np.eye(n, k=-1)
                if n:
                    A[g, 0, :] = -den[1:]
                D[g] = num[0]
                C[g, 0] = num[1:] - num[0] * den[1:]
            self.groups.append((idx, A, C, D, np.zeros((len(idx), n, 1))))

    def free_output(self) -> np.ndarray:
        out = np.zeros(self.B)
        for idx, _, C, _, x in self.groups:
            if x.shape[1]:
                out[idx] = np.matmul(C, x)[:, 0, 0]
        return out

    def step(self, u: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """y(k) for u(k) (every run), advancing x only where ``mask``."""
        y = self.free_output()
        for idx, A, _, D, x in self.groups:
            y[idx] += D * u[idx]
            if x.shape[1]:
                nxt = np.matmul(A, x)
                nxt[:, 0, 0] += u[idx]
                on = mask[idx]
                x[on] = nxt[on]
        return y

    def reset(self, mask: np.ndarray) -> None:
        for idx, _, _, _, x in self.groups:
            x[mask[idx]] = 0.0


class DiscreteBlock:
    """A :class:`DiscreteTF` with state, stepped once per sample: :class:`DiscreteBlocks` of one run."""

    ONE = np.ones(1, bool)

    def __init__(self, tf: DiscreteTF):
        self.dt = tf.dt
        self.blocks = DiscreteBlocks([tf])
        self.D = float(tf.num[0]) if len(tf.num) == len(tf.den) else 0.0

    @property
    def strictly_proper(self) -> bool:
        return self.D == 0.0

    def free_output(self) -> float:
        """C x(k): the output at sample k that does not depend on u(k) (all of it when D = 0)."""
        return float(self.blocks.free_output()[0])

    def step(self, u: float) -> float:
        """Return y(k) for input u(k) and advance the state to x(k+1)."""
        return float(self.blocks.step(np.array([u], dtype=float), self.ONE)[0])

    def reset(self) -> None:
        """Set the state to zero."""
        self.blocks.reset(self.ONE)
