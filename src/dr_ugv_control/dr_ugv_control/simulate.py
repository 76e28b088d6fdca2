"""Offline closed-loop simulation of one wheel-speed loop on the fast grid k = 0..K-1.

The real plant runs at T (exact ZOH discretization when it is continuous); the measured output is
y(k) = plant output at kT + d(kT); the measurement pattern decides which y(k) reach the strategy;
the strategy's command u(k) passes the actuator (saturation, dead zone) and is held over
[kT, (k+1)T). The strategy objects are the same ones the ROS controller node runs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dr_ugv_control.actuator import Actuator
from dr_ugv_control.blocks import DiscreteBlock
from dr_ugv_control.loopfile import LoopSpec
from dr_ugv_control.patterns import MeasurementPattern
from dr_ugv_control.strategies import make_strategy
from dr_ugv_control.synthesis import Design, design, discrete_tf

__all__ = ['SimResult', 'simulate', 'default_pattern']


@dataclass(frozen=True)
class SimResult:
    """Signals on the fast grid. ``u`` is the command, ``u_applied`` what reached the plant."""

    strategy: str
    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    u: np.ndarray
    u_applied: np.ndarray
    measured: np.ndarray

    def as_json(self) -> dict[str, list[float]]:
        return {'t': self.t.tolist(), 'r': self.r.tolist(), 'y': self.y.tolist(), 'u': self.u.tolist()}


def default_pattern(strategy: str, N: int) -> MeasurementPattern:
    """The paper's schedule: the fast loop measures every sample, IC and MBDR every N-th."""
    return MeasurementPattern(N=1 if strategy == 'fast' else N)


def simulate(loop: LoopSpec | Design, strategy: str, K: int, r: np.ndarray | float = 1.0,
             d: np.ndarray | float = 0.0, pattern: MeasurementPattern | None = None,
             actuator: Actuator | None = None) -> SimResult:
    """Simulate ``strategy`` (see ``strategies.STRATEGIES``) for K fast periods.

    r and d are sequences of length K (or constants): the reference r(kT) and the output
    disturbance d(kT). ``pattern`` defaults to :func:`default_pattern`.
    """
    if K < 1:
        raise ValueError(f'K must be >= 1, got {K}')
    des = (loop if isinstance(loop, Design) else design(loop)).require(strategy)
    r = np.broadcast_to(np.asarray(r, dtype=float), (K,))
    d = np.broadcast_to(np.asarray(d, dtype=float), (K,))
    pattern = pattern or default_pattern(strategy, des.N)
    actuator = actuator or Actuator()
    controller = make_strategy(strategy, des.controllers)
    plant = DiscreteBlock(discrete_tf(des.plant_T))
    y, u, ua = np.empty(K), np.empty(K), np.empty(K)
    measured = pattern.mask(K)
    for k in range(K):
        y[k] = plant.free_output() + d[k]
        u[k] = controller.update(r[k], y[k] if measured[k] else None)
        ua[k] = actuator(u[k])
        plant.step(ua[k])
    return SimResult(strategy, np.arange(K) * des.T, np.array(r), y, u, ua, measured)
