"""The wheel loop's safety rule around a strategy, the same in the node and in the offline run.

When the newest valid sample is older than ``max_age`` the loop stops: u = 0 V and the strategy is reset.
It (re)starts on the first slow-grid period (k mod N = 0) with a fresh sample, which is also how it
starts, so that the MBDR slow grid of the strategy is the sensor's k mod N = 0. The age is counted in
periods of the fast grid, in integer nanoseconds as the nodes' stamps are (the loop reads no clock).
"""
from __future__ import annotations

import numpy as np

from dr_ugv_control.patterns import on_slow_grid
from dr_ugv_control.strategies import Strategy

__all__ = ['MAX_SAMPLE_AGE', 'LoopSupervisor', 'sample_age', 'stale', 'restarts']

# s: the default of the wheel controller's max_sample_age, and of the offline run
MAX_SAMPLE_AGE = 1.0


# The rule, on scalars or on arrays of runs (the batched runner's): one definition for both.
def sample_age(k, since, period_ns):
    """The age (s) at period k of the newest sample, taken at period ``since`` (or the start)."""
    return (k - since) * period_ns * 1e-9


def stale(age, max_age):
    """The sample is too old (``max_age`` 0: never)."""
    return np.logical_and(max_age > 0, age > max_age)


def restarts(running, is_stale, k, N):
    """A stopped loop (re)starts on the slow grid (k mod N = 0) once its sample is fresh."""
    waiting = np.logical_and(np.logical_not(running), np.logical_not(is_stale))
    return np.logical_and(waiting, on_slow_grid(k, N))


class LoopSupervisor:
    """``strategy`` run at period T (s) with ratio N under the stale-sample rule (0 s: never stale).

    :meth:`step` gives u(k); ``running``, ``signals`` (the strategy's, empty while stopped), ``counts``
    (samples used and missing, stale stops, periods stopped, restarts) and ``stopped_age`` (s, the sample
    age when the last stop happened, at the step that stopped) say what happened.
    """

    def __init__(self, strategy: Strategy, N: int, period: float, max_age: float = MAX_SAMPLE_AGE):
        self.strategy, self.N, self.max_age = strategy, N, max_age
        self.period_ns = round(period * 1e9)
        self.running = False
        self.start: int | None = None
        self.last_sample: int | None = None
        self.signals: dict[str, float] = {}
        self.stopped_age: float | None = None
        self.counts = dict.fromkeys(('samples_used', 'samples_missing', 'stale', 'stale_periods', 'restarts',
                                     'periods'), 0)

    def step(self, k: int, r: float, y: float | None, sampled: bool) -> float:
        """u(k) for reference r and sample y (None when none is valid; ``sampled``: one was due)."""
        c = self.counts
        if self.start is None:
            self.start = k
        if y is not None:
            self.last_sample = k
        elif sampled:
            c['samples_missing'] += 1
        age = sample_age(k, self.last_sample if self.last_sample is not None else self.start, self.period_ns)
        too_old = bool(stale(age, self.max_age))
        self.stopped_age = None
        if self.running and too_old:
            self.running = False
            c['stale'] += 1
            self.stopped_age = age
        if restarts(self.running, too_old, k, self.N):
            c['restarts'] += c['periods'] > 0
            self.strategy.reset()
            self.running = True
        c['periods'] += 1
        if not self.running:
            c['stale_periods'] += too_old
            self.signals = {}
            return 0.0
        u = self.strategy.update(r, y)
        self.signals = self.strategy.signals
        c['samples_used'] += y is not None
        return u
