"""The period bookkeeping every node shares: stamped inputs collected by period k, taken in order, once.

Pure Python, no ROS: the nodes turn a stamp into k (:class:`.periods.PeriodClock`) and hand the message
here; the same rules hold in every node and are unit-tested without DDS (docs/architecture.md, lockstep).
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ['PeriodInputs', 'REJECTED']

# verdict of a rejected input -> the diagnostics counter it goes to
REJECTED = {'off_grid': 'rejected_off_grid', 'old': 'rejected_out_of_order', 'repeat': 'repeated'}


class PeriodInputs:
    """Inputs of several topics, stamped t_k, collected by period k and taken in order, each period once.

    :meth:`offer` keeps an input of period k, or rejects it: ``off_grid`` (no k: the stamp is off the
    grid), ``old`` (a period before the last one taken, or before ``start``: out of order), ``repeat``
    (that topic's input of period k is kept or taken already); each rejection is passed to ``count`` by its
    counter name.

    :meth:`take` hands on the next period once it is complete (every topic ``needs(k, have)`` names has its
    input) or can no longer be: every missing input's topic has delivered a later period, and as each topic
    arrives in order that input was lost (in real time only; in lockstep nothing is lost). The first period
    is ``start``, else the lowest one offered on a ``leads`` topic (default: any). :meth:`take_latest`
    takes the newest one instead.
    """

    def __init__(self, topics: Iterable[str], start: int | None = None, leads: Iterable[str] | None = None,
                 count: Callable[[str], Any] | None = None):
        self.buffers: dict[str, dict[int, Any]] = {t: {} for t in topics}
        self.latest = dict.fromkeys(self.buffers, -1)
        self.start = start
        self.done = None if start is None else start - 1     # the last period taken
        self.leads = tuple(leads) if leads is not None else tuple(self.buffers)
        self.count = count or (lambda name: None)

    def offer(self, topic: str, k: int | None, value: Any) -> str:
        """Keep ``value`` as ``topic``'s input of period k; the verdict: ``new`` or why it was rejected."""
        buffer = self.buffers[topic]
        if k is None:
            verdict = 'off_grid'
        elif (self.done is not None and k < self.done) or (self.start is not None and k < self.start):
            verdict = 'old'
        elif k == self.done or k in buffer:
            verdict = 'repeat'
        else:
            buffer[k] = value
            self.latest[topic] = max(self.latest[topic], k)
            return 'new'
        self.count(REJECTED[verdict])
        return verdict

    def next_period(self) -> int | None:
        """The period to take next (None before the first one is known)."""
        if self.done is not None:
            return self.done + 1
        first = [k for t in self.leads for k in self.buffers[t]]
        return min(first) if first else None

    def take(self, needs: Callable[[int, Mapping[str, Any]], Iterable[str]] | None = None) \
            -> tuple[int, dict[str, Any], bool] | None:
        """(k, the inputs of period k by topic, complete) for the next period, or None while it waits."""
        k = self.next_period()
        if k is None:
            return None
        have = {t: b[k] for t, b in self.buffers.items() if k in b}
        missing = [t for t in (needs(k, have) if needs else self.buffers) if t not in have]
        if missing and not all(self.latest[t] > k for t in missing):
            return None
        for buffer in self.buffers.values():
            for j in [j for j in buffer if j <= k]:
                del buffer[j]
        self.done = k
        return k, have, not missing

    def take_latest(self) -> tuple[int, dict[str, Any]] | None:
        """(k, inputs) of the newest period offered, dropping the ones before it (a node that holds the
        newest input, in real time); None when nothing is kept."""
        kept = [k for b in self.buffers.values() for k in b]
        if not kept:
            return None
        k = max(kept)
        have = {t: b[k] for t, b in self.buffers.items() if k in b}
        for buffer in self.buffers.values():
            buffer.clear()
        self.done = k
        return k, have
