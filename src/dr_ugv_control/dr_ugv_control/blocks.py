"""Stateful discrete-time SISO blocks, in numpy alone.

A :class:`DiscreteTF` is a discrete transfer function as plain coefficients; a :class:`DiscreteBlock` is its
run-time form: it keeps the state x(k) and advances it one sample per :meth:`DiscreteBlock.step`. The same
object runs in the offline simulator, in the ROS nodes and in the tests; a :class:`BlockBank` is many of them
(one per run of the batched runner) stepped together by the same rule. Neither imports python-control, so
that a node that is handed its coefficients starts without it (the synthesis, :mod:`.synthesis`, makes them).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dr_ugv_control.masks import positions

__all__ = ['DiscreteTF', 'DiscreteBlock', 'BlockBank', 'block', 'canonical_form', 'output', 'advance']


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


def canonical_form(tf: DiscreteTF) -> tuple[np.ndarray, np.ndarray, float]:
    """(A, C, D) of ``tf`` in the controllable canonical form (the realization scipy's tf2ss gives), with
    B = e_1: x(k+1) = A x(k) + e_1 u(k), y(k) = C x(k) + D u(k). C is a row (1, n)."""
    den = np.asarray(tf.den)
    num = np.r_[np.zeros(len(den) - len(tf.num)), tf.num]
    n = len(den) - 1
    A = np.eye(n, k=-1)
    if n:                      # n = 0: a static gain, y = D u
        A[0, :] = -den[1:]
    D = float(num[0])
    return A, (num[1:] - D * den[1:])[None, :], D


def output(C: np.ndarray, x: np.ndarray) -> np.ndarray:
    """C x(k) of one block (x: (n, 1)) or of a stack of blocks of one order (C: (G, 1, n), x: (G, n, 1))."""
    return np.matmul(C, x)[..., 0, 0]


def advance(A: np.ndarray, x: np.ndarray, u) -> np.ndarray:
    """x(k+1) = A x(k) + e_1 u(k), for one block or a stack (as :func:`output`); n >= 1."""
    nxt = np.matmul(A, x)
    nxt[..., 0, 0] += u
    return nxt


class DiscreteBlock:
    """A :class:`DiscreteTF` with state, stepped once per sample (:func:`canonical_form`, :func:`output`,
    :func:`advance`). ``where`` (false: the state stays) is the mask of a :class:`BlockBank`, for one.
    """

    def __init__(self, tf: DiscreteTF):
        self.dt = tf.dt
        self.A, self.C, self.D = canonical_form(tf)
        self.x = np.zeros((self.A.shape[0], 1))

    @property
    def strictly_proper(self) -> bool:
        return self.D == 0.0

    def free_output(self) -> float:
        """C x(k): the output at sample k that does not depend on u(k) (all of it when D = 0)."""
        return float(output(self.C, self.x))

    def step(self, u: float, where: bool = True) -> float:
        """Return y(k) for input u(k) and advance the state to x(k+1) (if ``where``)."""
        y = float(output(self.C, self.x)) + self.D * u
        if where and self.x.shape[0]:
            self.x = advance(self.A, self.x, u)
        return y

    def reset(self, where: bool = True) -> None:
        """Set the state to zero (if ``where``)."""
        if where:
            self.x = np.zeros((self.A.shape[0], 1))


class BlockBank:
    """One :class:`DiscreteBlock` per element of ``tfs``, stepped together: inputs, outputs and masks
    (``where``) are arrays over them. Blocks of one order are stacked, and stacked matmuls round as one
    block's do (an einsum or a padded order would not: the products would be summed in another order)."""

    def __init__(self, tfs: Sequence[DiscreteTF]):
        self.size = len(tfs)
        forms = [canonical_form(tf) for tf in tfs]
        orders = np.array([f[0].shape[0] for f in forms])
        self.groups = []                 # (blocks, A, C, D, x) per order
        for n in np.unique(orders):
            at = np.flatnonzero(orders == n)
            A, C, D = (np.stack([forms[b][j] for b in at]) for j in range(3))
            self.groups.append((positions(at), A, C, D, np.zeros((len(at), n, 1))))

    @property
    def strictly_proper(self) -> bool:
        return all((D == 0.0).all() for _, _, _, D, _ in self.groups)

    def free_output(self) -> np.ndarray:
        out = np.zeros(self.size)
        for idx, _, C, _, x in self.groups:
            out[idx] = output(C, x)
        return out

    def step(self, u: np.ndarray, where: np.ndarray) -> np.ndarray:
        y = self.free_output()
        for idx, A, _, D, x in self.groups:
            y[idx] += D * u[idx]
            if x.shape[1]:
                np.copyto(x, advance(A, x, u[idx]), where=where[idx][:, None, None])
        return y

    def reset(self, where: np.ndarray) -> None:
        for idx, _, _, _, x in self.groups:
            x[where[idx]] = 0.0


def block(tf: DiscreteTF | Sequence[DiscreteTF]) -> DiscreteBlock | BlockBank:
    """The block of ``tf``, or the bank of a sequence of them."""
    return DiscreteBlock(tf) if isinstance(tf, DiscreteTF) else BlockBank(tf)
