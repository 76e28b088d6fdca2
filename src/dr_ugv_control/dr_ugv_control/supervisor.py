"""The wheel loop's safety rule around a strategy, the same in the node and in the offline run.

When the newest valid sample is older than ``max_age`` the loop stops: u = 0 V and the strategy is reset.
Unless told otherwise a loop's maximum age is tied to its own rate (:func:`default_max_age`): the larger of
1 s and the time of ``LOST_IN_A_ROW`` lost slow samples in a row, so that a loop with a long slow period N T
is not stopped by one lost sample.
It (re)starts on the first slow-grid period (k mod N = 0) with a fresh sample, which is also how it
starts (before its first sample the loop gives 0 V), so that the MBDR slow grid of the strategy is the
sensor's k mod N = 0. The age is counted in
periods of the fast grid, in integer nanoseconds as the nodes' stamps are (the loop reads no clock).
"""
from __future__ import annotations

import math

from dr_ugv_control.masks import measured, negate, select, some
from dr_ugv_control.patterns import on_slow_grid
from dr_ugv_control.strategies import Strategy

__all__ = ['MAX_SAMPLE_AGE', 'LOST_IN_A_ROW', 'LoopSupervisor', 'default_max_age', 'sample_age', 'stale',
           'restarts']

# s: the least default maximum age (the wheel controller's max_sample_age, the offline run)
MAX_SAMPLE_AGE = 1.0
LOST_IN_A_ROW = 2      # slow samples a loop rides through on its own rate before the default age stops it


def default_max_age(N, period: float):
    """The maximum sample age (s) of a loop at ratio N and period T unless told: the larger of
    MAX_SAMPLE_AGE and (LOST_IN_A_ROW + 1) N T (N: a number or an array of a bank's loops)."""
    rate = (LOST_IN_A_ROW + 1) * N * period
    return select(rate > MAX_SAMPLE_AGE, rate, MAX_SAMPLE_AGE)


# The rule, on one loop's numbers or on arrays of a bank's loops: one definition for both.
def sample_age(k, since, period_ns):
    """The age (s) at period k of the newest sample, taken at period ``since``."""
    return (k - since) * period_ns * 1e-9


def stale(age, max_age):
    """The sample is too old (``max_age`` 0: never)."""
    return (max_age > 0) & (age > max_age)


def restarts(running, is_stale, k, N):
    """A stopped loop (re)starts on the slow grid (k mod N = 0) once its sample is fresh."""
    return negate(running) & negate(is_stale) & on_slow_grid(k, N)


class LoopSupervisor:
    """``strategy`` run at period T (s) with ratio N under the stale-sample rule (``max_age``, s: 0 never
    stale, None :func:`default_max_age`); for a bank of loops (a strategy bank, N an array), the rule for
    each loop.

    :meth:`step` gives u(k); ``running``, ``signals`` (the strategy's, empty while stopped), ``counts``
    (samples used and missing, stale stops, periods stopped, restarts) and ``stopped_age`` (s, the sample
    age when the last stop happened, at the step that stopped; NaN otherwise) say what happened.
    """

    def __init__(self, strategy: Strategy, N, period: float, max_age: float | None = None):
        self.strategy, self.N = strategy, N
        self.max_age = default_max_age(N, period) if max_age is None else max_age
        self.period_ns = round(period * 1e9)
        self.running = False
        self.started = False            # it has run before (a start after that is a restart)
        self.last_sample = -1           # the period of the newest valid sample (-1: none yet)
        self.signals: dict = {}
        self.stopped_age = math.nan
        self.counts = dict.fromkeys(('samples_used', 'samples_missing', 'stale', 'stale_periods', 'restarts',
                                     'periods'), 0)

    def step(self, k: int, r, y, sampled):
        """u(k) for reference r and sample y (None or NaN when none is valid; ``sampled``: one was due)."""
        c = self.counts
        has = measured(y)
        self.last_sample = select(has, k, self.last_sample)
        c['samples_missing'] += negate(has) & sampled
        # no sample yet: as old as can be, so that a loop never starts blind (on a robot whose sensor is
        # not yet there, it would run open loop into saturation); with the rule off (max_age 0) it starts
        age = select(self.last_sample >= 0, sample_age(k, self.last_sample, self.period_ns), math.inf)
        too_old = stale(age, self.max_age)
        stops = self.running & too_old
        c['stale'] += stops
        self.stopped_age = select(stops, age, math.nan)
        self.running = self.running & negate(too_old)
        begins = restarts(self.running, too_old, k, self.N)
        if some(begins):
            c['restarts'] += begins & self.started
            self.strategy.reset(begins)
            self.running = self.running | begins
            self.started = self.started | begins
        c['periods'] += 1
        c['stale_periods'] += negate(self.running) & too_old
        if not some(self.running):
            self.signals = {}
            return select(self.running, 0.0, 0.0)      # 0 V (in a bank, for each loop)
        u = self.strategy.update(r, y, self.running)
        self.signals = self.strategy.signals
        c['samples_used'] += self.running & has
        return select(self.running, u, 0.0)
