"""Static actuator non-linearities of a DC servo: battery saturation and friction dead zone."""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ['Actuator']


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

    def saturated(self, u: float) -> bool:
        return abs(u) > self.saturation

    def in_dead_zone(self, u: float) -> bool:
        return abs(u) <= self.dead_zone and self.dead_zone > 0

    def __call__(self, u: float) -> float:
        v = min(max(u, -self.saturation), self.saturation)
        if abs(v) <= self.dead_zone:
            return 0.0
        return v - math.copysign(self.dead_zone, v)
