"""Stateful discrete-time SISO blocks, in numpy alone.

A :class:`DiscreteTF` is a discrete transfer function as plain coefficients; a :class:`DiscreteBlock` is its
run-time form: it keeps the state x(k) and advances it one sample per :meth:`DiscreteBlock.step`. The same
object runs in the offline simulator, in the ROS nodes and in the tests. Neither imports python-control, so
that a node that is handed its coefficients starts without it (the synthesis, :mod:`.synthesis`, makes them).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ['DiscreteTF', 'DiscreteBlock']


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


class DiscreteBlock:
    """A :class:`DiscreteTF` with state, stepped once per sample.

    x(k+1) = A x(k) + B u(k),  y(k) = C x(k) + D u(k), in the controllable canonical form (the realization
    scipy's tf2ss gives).
    """

    def __init__(self, tf: DiscreteTF):
        den = np.asarray(tf.den)
        num = np.r_[np.zeros(len(den) - len(tf.num)), tf.num]
        n = len(den) - 1
        self.dt = tf.dt
        self.A = np.eye(n, k=-1)
        if n:                      # n = 0: a static gain, y = D u
            self.A[0, :] = -den[1:]
        self.B = np.eye(n)[0] if n else np.zeros(0)
        self.D = float(num[0])
        self.C = num[1:] - self.D * den[1:]
        self.x = np.zeros(n)

    @property
    def strictly_proper(self) -> bool:
        return self.D == 0.0

    def free_output(self) -> float:
        """C x(k): the output at sample k that does not depend on u(k) (all of it when D = 0)."""
        return float(self.C @ self.x)

    def step(self, u: float) -> float:
        """Return y(k) for input u(k) and advance the state to x(k+1)."""
        y = float(self.C @ self.x) + self.D * u
        self.x = self.A @ self.x + self.B * u
        return y

    def reset(self) -> None:
        """Set the state to zero."""
        self.x = np.zeros(self.A.shape[0])
