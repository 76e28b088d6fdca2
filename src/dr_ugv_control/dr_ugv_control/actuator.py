"""Static actuator non-linearities of a DC servo: battery saturation and friction dead zone."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ['Actuator', 'actuate', 'saturated', 'in_dead_zone']


def actuate(u, saturation, dead_zone):
    """(terminal voltage, effective voltage) for command u (V): the battery clip to [-saturation,
    saturation], then the dead zone; on scalars or arrays (of runs: the batched runner's)."""
    v = np.minimum(np.maximum(u, -saturation), saturation)
    return v, np.where(np.abs(v) <= dead_zone, 0.0, v - np.copysign(dead_zone, v))[()]


def saturated(u, saturation):
    """The command is clipped by the battery."""
    return np.abs(u) > saturation


def in_dead_zone(u, dead_zone):
    """The command is inside a dead zone (of width > 0)."""
    return np.logical_and(np.abs(u) <= dead_zone, dead_zone > 0)


@dataclass(frozen=True)
class Actuator:
    """Voltage path from the command u to the voltage that moves the motor.

    The driver first clips the command to the battery, ``|u| <= saturation`` (V), then the motor's
    static friction removes a dead zone: inputs with ``|u| <= dead_zone`` (V) give nothing, larger
    ones are shifted toward zero by ``dead_zone`` (the continuous dead-zone model). ``inf`` and 0
    switch the two effects off.
    """

    saturation: float = math.inf
    dead_zone: float = 0.0

    def __post_init__(self):
        if not self.saturation > 0:
            raise ValueError(f'saturation must be > 0 V, got {self.saturation}')
        if not 0 <= self.dead_zone < self.saturation:
            raise ValueError(f'dead_zone must be in [0, saturation), got {self.dead_zone}')

    def saturated(self, u):
        return saturated(u, self.saturation)

    def in_dead_zone(self, u):
        return in_dead_zone(u, self.dead_zone)

    def __call__(self, u):
        """The effective voltage that moves the motor (V)."""
        return actuate(u, self.saturation, self.dead_zone)[1]
