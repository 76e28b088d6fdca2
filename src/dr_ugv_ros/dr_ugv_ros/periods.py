"""The fast grid t_k = k T: period index <-> message stamp, exactly, in integer nanoseconds."""
from __future__ import annotations

from builtin_interfaces.msg import Time

__all__ = ['STAMP_TOLERANCE_NS', 'PeriodClock', 'stamp_ns', 'stamp_seconds']

# A stamp counts as period k when it is within this of k T (ns); stamps made by PeriodClock are exact.
STAMP_TOLERANCE_NS = 1000


def stamp_ns(stamp: Time) -> int:
    """A message stamp in integer ns."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def stamp_seconds(stamp: Time) -> float:
    """A message stamp in s (a float: for what computes with it, not for the grid)."""
    return stamp.sec + stamp.nanosec * 1e-9


class PeriodClock:
    """The fast grid t_k = k T: period index <-> builtin_interfaces/Time, exactly, in integer ns."""

    def __init__(self, period: float):
        self.period = float(period)
        self.period_ns = round(self.period * 1e9)
        if self.period_ns <= 0:
            raise ValueError(f'period must be >= 1 ns, got {period!r}')

    def stamp(self, k: int) -> Time:
        """t_k as a message stamp."""
        ns = k * self.period_ns
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def index(self, stamp: Time) -> int | None:
        """The period k of a stamp, or None when the stamp is off the grid (more than 1 us from k T)."""
        return self.index_ns(stamp_ns(stamp))

    def index_ns(self, ns: int) -> int | None:
        """:meth:`index` of a time in integer ns."""
        k = (ns + self.period_ns // 2) // self.period_ns
        return k if abs(ns - k * self.period_ns) <= STAMP_TOLERANCE_NS else None

    def floor_index(self, ns: int) -> int:
        """The last period k with k T <= ns (for a clock reading in ns)."""
        return ns // self.period_ns

    def seconds(self, k: int) -> float:
        return k * self.period_ns * 1e-9
