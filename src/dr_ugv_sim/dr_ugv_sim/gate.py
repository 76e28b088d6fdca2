"""The slow position-sensor gate: which fast periods get a measurement, what it costs, and input hygiene.

The true state at t_k = k T comes in every fast period; the gate lets it through as a measurement when
the :class:`dr_ugv_control.patterns.MeasurementPattern` has sample k (every N-th, eq. 1, minus losses).
k = round(t_k / T). Inputs with a non-finite stamp or value, or whose k does not exceed the last accepted
one, are rejected and counted; they never reach the pattern, the counters or the energy. A period without
a measurement at all (a robot's sensor delivered none: :meth:`SensorGate.miss`) is a lost sample where one
was scheduled. The pattern counts from the first accepted period (rounded down to the slow grid), so that
its loss draws do not depend on where a robot's clock starts.

Sensor energy (sec. 7.2: the position sensor is the energy-consuming part that motivates N > 1):
E = idle_power * elapsed + triggered * energy_per_sample. A lost sample still costs a measurement (the
sensor fired; the reading did not arrive), so triggered = taken + lost.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from dr_ugv_base.limits import LOSS_P, PERIOD_S, PHYSICAL, RATIO_N, SEED, check_fields, setting
from dr_ugv_control.patterns import KINDS, MeasurementPattern

from .energy import sensor_energy

__all__ = ['GateParams', 'GateDecision', 'SensorGate', 'finite_input', 'SAMPLE', 'NONE', 'REJECTED_NONFINITE',
           'REJECTED_ORDER']

SAMPLE, NONE = 'sample', 'none'
REJECTED_NONFINITE, REJECTED_ORDER = 'rejected_nonfinite', 'rejected_out_of_order'


@dataclass(frozen=True)
class GateParams:
    """Gate parameters.

    period T (s): the fast period, 0.1 s (eq. 13). N, kind, p_loss, burst_stay, seed: the
    :class:`~dr_ugv_control.patterns.MeasurementPattern` (N = 3, the paper's T0 = 0.3 s).
    energy_per_sample (J) and idle_power (W): assumptions for the paper's HC-SR04 ultrasonic sensor
    (sec. 7), from its datasheet: 5 V, 2 mA quiescent -> 0.01 W idle; 15 mA while ranging, over the
    60 ms measurement cycle it recommends -> (15 - 2) mA * 5 V * 60 ms = 3.9 mJ above idle per sample.
    """

    period: float = setting(0.1, 'fast period T', PERIOD_S, 's')
    N: int = setting(3, 'sample every N-th fast period (eq. 1)', RATIO_N)
    kind: str = setting('periodic', 'which scheduled samples are lost', param='pattern.kind', choices=KINDS)
    p_loss: float = setting(0.0, 'random: loss probability of a scheduled sample; bursts: probability a '
                            'burst starts', LOSS_P, param='pattern.p_loss')
    burst_stay: float = setting(0.0, 'bursts: probability a burst goes on', LOSS_P,
                                param='pattern.burst_stay')
    seed: int = setting(0, 'seed of the loss draws', SEED, param='pattern.seed')
    energy_per_sample: float = setting(3.9e-3, 'sensor energy per measurement above idle (HC-SR04 estimate)',
                                       PHYSICAL, 'J', param='energy.per_sample')
    idle_power: float = setting(0.01, 'sensor idle power', PHYSICAL, 'W', param='energy.idle_power')

    def __post_init__(self):
        check_fields(self)
        self.pattern()  # MeasurementPattern validates N, kind, p_loss, burst_stay (ValueError naming them)

    def pattern(self) -> MeasurementPattern:
        """A fresh pattern (its loss draws start over from ``seed``)."""
        return MeasurementPattern(N=self.N, kind=self.kind, p_loss=self.p_loss, burst_stay=self.burst_stay,
                                  seed=self.seed)


@dataclass(frozen=True)
class GateDecision:
    """The gate's answer for one input: status (SAMPLE, NONE or a REJECTED_* reason), k (None if rejected)."""

    status: str
    k: int | None

    @property
    def passed(self) -> bool:
        """True when the input goes out as a measurement."""
        return self.status == SAMPLE


def finite_input(*parts):
    """Whether the gate takes an input: every value of every part finite. A part is a number, an input's
    values, or (the batched runner's) one row of values per run: then one answer per run."""
    return np.logical_and.reduce([np.isfinite(np.atleast_1d(np.asarray(p, dtype=float))).all(axis=-1)
                                  for p in parts])


class SensorGate:
    """The sensor gate, fed once per fast period with the stamped true state."""

    def __init__(self, params: GateParams):
        self.params = params
        self._pattern = params.pattern()
        self.taken = 0
        self.skipped = 0
        self.lost = 0
        self.rejected_nonfinite = 0
        self.rejected_out_of_order = 0
        self._first: float | None = None
        self._last: float | None = None
        self._last_k: int | None = None
        self._k0 = 0            # the pattern's period 0: the first accepted one, on the slow grid

    def offer(self, stamp: float, values: Iterable[float]) -> GateDecision:
        """Decide on the state stamped ``stamp`` (s); ``values`` (pose, wheel speeds) are checked finite.

        Accepted inputs get SAMPLE (publish it) or NONE; rejected ones are counted, never passed.
        """
        if not finite_input(stamp, list(values)):
            self.rejected_nonfinite += 1
            return GateDecision(REJECTED_NONFINITE, None)
        k = self._accept(stamp)
        if k is None:
            return GateDecision(REJECTED_ORDER, None)
        if self._pattern.available(k - self._k0):
            self.taken += 1
            return GateDecision(SAMPLE, k)
        return self._none(k)

    def miss(self, stamp: float) -> GateDecision:
        """Period ``stamp`` (s) without a measurement: a scheduled sample is lost (the sensor fired, nothing
        came), any other period skipped; out of order or a non-finite stamp, rejected as by :meth:`offer`."""
        if not finite_input(stamp):
            self.rejected_nonfinite += 1
            return GateDecision(REJECTED_NONFINITE, None)
        k = self._accept(stamp)
        if k is None:
            return GateDecision(REJECTED_ORDER, None)
        self._pattern.available(k - self._k0)        # the pattern's draws stay those of its periods
        return self._none(k)

    def scheduled(self, stamp: float) -> bool:
        """Whether the period of ``stamp`` (s) is on the slow grid: a sample slot."""
        return bool(self._pattern.scheduled(round(stamp / self.params.period) - self._k0))

    def _accept(self, stamp: float) -> int | None:
        """The period k of an accepted stamp, or None (counted) when it does not follow the last one."""
        k = round(stamp / self.params.period)
        if self._last_k is not None and k <= self._last_k:
            self.rejected_out_of_order += 1
            return None
        if self._first is None:
            self._first, self._k0 = stamp, k - k % self.params.N
        self._last_k, self._last = k, stamp
        return k

    def _none(self, k: int) -> GateDecision:
        self.skipped += 1
        self.lost += self._pattern.scheduled(k - self._k0)
        return GateDecision(NONE, k)

    @property
    def elapsed(self) -> float:
        """Time (s) from the first to the last accepted stamp."""
        return 0.0 if self._first is None else self._last - self._first

    @property
    def triggered(self) -> int:
        """Measurements the sensor made: taken plus lost."""
        return self.taken + self.lost

    @property
    def energy(self) -> float:
        """Sensor energy so far (J), see the module doc."""
        p = self.params
        return float(sensor_energy(self.elapsed, self.triggered, p.energy_per_sample, p.idle_power))
