"""Node counters as diagnostic_msgs on /diagnostics, published on the period grid (deterministic)."""
from __future__ import annotations

from collections.abc import Callable, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from .endpoints import publisher
from .periods import PeriodClock

__all__ = ['Counters']


class Counters:
    """Named counters published as one diagnostic_msgs/DiagnosticStatus on /diagnostics.

    Publication is driven by the period index, not by a timer, so that in lockstep the diagnostics are
    part of the deterministic output: once per ``every_s`` seconds of stamps, stamped t_k.
    """

    WARN_KEYS = ('rejected_nonfinite', 'rejected_out_of_order', 'rejected_off_grid', 'stale')

    def __init__(self, node: Node, clock: PeriodClock, every_s: float, keys: Sequence[str]):
        self.node = node
        self.clock = clock
        self.values: dict[str, float] = {key: 0 for key in keys}
        self.every = max(1, round(every_s / clock.period)) if every_s > 0 else 0
        self._last_slot: int | None = None
        self._pub = publisher(node, '/diagnostics', DiagnosticArray)

    def inc(self, key: str, n: int = 1) -> None:
        self.values[key] = self.values.get(key, 0) + n

    def tick(self, k: int, extra: Callable[[], dict[str, float | str]] | None = None,
             force: bool = False) -> None:
        """Publish when period k starts a new diagnostics slot (k // every increased), or if ``force``."""
        if not self.every:
            return
        slot = k // self.every
        if not force and self._last_slot is not None and slot <= self._last_slot:
            return
        self._last_slot = slot
        values = dict(self.values)
        if extra:
            values.update(extra())
        warn = any(values.get(key, 0) for key in self.WARN_KEYS)
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
            name=self.node.get_fully_qualified_name(), hardware_id='dr_ugv',
            message='inputs rejected (see values)' if warn else 'ok',
            values=[KeyValue(key=key, value=_fmt(v)) for key, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.clock.stamp(k)
        self._pub.publish(msg)


def _fmt(value) -> str:
    return repr(value) if isinstance(value, float) else str(value)
