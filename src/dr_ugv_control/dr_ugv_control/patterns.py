"""Which fast samples k of the output are actually measured.

The sensor is scheduled every N fast periods (k mod N = 0, eq. 1); a pattern may also lose some
of the scheduled samples. Losses are drawn from a seeded generator and cached in sample order,
so a pattern answers the same for sample k whether it is asked online (a ROS node, one k at a
time) or offline (the simulator, for a whole grid), and whatever the order of the questions.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dr_ugv_base.limits import LOSS_P, check

__all__ = ['MeasurementPattern', 'on_slow_grid']

KINDS = ('periodic', 'random', 'bursts')



def on_slow_grid(k, N):
    """Whether fast period k is on the slow grid, k mod N = 0 (eq. 1): where a sample is scheduled and MBDR's
    G1 steps. Numbers or arrays (the batched runner's runs)."""
    return k % N == 0

@dataclass
class MeasurementPattern:
    """Sensor schedule on the fast grid.

    kind: ``periodic`` (every N-th sample, the paper), ``random`` (each scheduled sample lost
    independently with probability ``p_loss``) or ``bursts`` (Gilbert two-state losses: a
    scheduled sample starts a burst with probability ``p_loss``; a burst goes on with
    probability ``burst_stay``, so bursts last 1/(1 - burst_stay) scheduled samples on average).
    """

    N: int = 1
    kind: str = 'periodic'
    p_loss: float = 0.0
    burst_stay: float = 0.0
    seed: int = 0
    _lost: list[bool] = field(default_factory=list, init=False, repr=False)
    _rng: np.random.Generator | None = field(default=None, init=False, repr=False)

    def __post_init__(self):
        if not isinstance(self.N, int) or isinstance(self.N, bool) or self.N < 1:
            raise ValueError(f'N must be an integer >= 1, got {self.N!r}')
        if self.kind not in KINDS:
            raise ValueError(f'pattern kind must be one of {", ".join(KINDS)}, got {self.kind!r}')
        for name in ('p_loss', 'burst_stay'):
            check(name, getattr(self, name), LOSS_P)
        self._rng = np.random.default_rng(self.seed)

    def scheduled(self, k: int) -> bool:
        """True on the slow grid (:func:`on_slow_grid`)."""
        return on_slow_grid(k, self.N)

    def available(self, k: int) -> bool:
        """True when the output sample at fast instant k is measured."""
        if k < 0 or not self.scheduled(k):
            return False
        if self.kind == 'periodic':
            return True
        j = k // self.N
        while len(self._lost) <= j:
            self._lost.append(self._draw())
        return not self._lost[j]

    def mask(self, K: int) -> np.ndarray:
        """available(k) for k = 0..K-1 as a boolean array (asked on the slow grid only: off it, no sample)."""
        out = np.zeros(K, dtype=bool)
        grid = np.flatnonzero(on_slow_grid(np.arange(K), self.N))
        out[grid] = [self.available(int(k)) for k in grid]
        return out

    def _draw(self) -> bool:
        u = self._rng.random()
        if self.kind == 'bursts' and self._lost and self._lost[-1]:
            return u < self.burst_stay
        return u < self.p_loss
