"""Two recordings of one scenario, message by message: does a run reproduce another (``scenario replay``,
the load test)? From the bags alone; no ROS import."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from dr_ugv_bag import BagError, open_bag, read_raw
from dr_ugv_bag.stamps import stamps_ns
from dr_ugv_bag.types import typestore
from dr_ugv_bag.verify import PUBLISH_COUNTS, RUN_OUTCOME

__all__ = ['compare_bags', 'last_clock', 'STATEMENTS']

# What the nodes and the runner say about a run, not its messages: a replay stopped at the same period as a
# run stopped at its goal ends differently and publishes a few periods' fewer messages.
STATEMENTS = {PUBLISH_COUNTS, RUN_OUTCOME}


def last_clock(bag) -> float:
    """The run's last simulated time (s): its newest /clock."""
    clocks = read_raw(bag, ['/clock'])['/clock']
    if not len(clocks):
        raise BagError(bag.path, 'no /clock message: cannot tell how long the run was')
    return int(stamps_ns(clocks.buf, clocks.starts, clocks.lengths, 'rosgraph_msgs/msg/Clock').max()) * 1e-9


def compare_bags(original: Path, replayed: Path) -> list[str]:
    """Message-by-message differences between two runs of a scenario (empty: identical).

    Messages are compared by content: each is decoded and serialized again by rosbags, because DDS
    leaves the CDR alignment padding uninitialized, so equal messages need not have equal bytes. Messages
    with a stamp (dr_ugv_bag.stamps) are compared up to the period before the last one both runs
    reached (its downstream messages may be cut by the stop), ordered by stamp (several nodes publish
    /diagnostics, in any interleaving); messages without one in the order they were published, over the
    messages both runs have, and the counts may differ by one period's worth (a run stopped by a signal
    may end a period before the other). The :data:`STATEMENTS` are not compared.
    """
    a, b = open_bag(original), open_bag(replayed)
    store = typestore()
    raws = {bag.path: read_raw(bag, sorted(bag.topics)) for bag in (a, b)}
    last = min(_last_stamp(raws[bag.path]['/clock'], bag) for bag in (a, b))
    problems = []
    for n in sorted((set(a.topics) | set(b.topics)) - STATEMENTS):
        if n not in a.topics or n not in b.topics:
            problems.append(f'{n}: only in {"the replay" if n in b.topics else "the original"}')
            continue
        msgtype = a.topics[n].msgtype

        def content(raw, msgtype=msgtype):
            return [bytes(store.serialize_cdr(store.deserialize_cdr(bytes(raw.message(i)), msgtype), msgtype))
                    for i in range(len(raw))]
        ra, rb = raws[a.path][n], raws[b.path][n]
        sa, sb = (stamps_ns(r.buf, r.starts, r.lengths, msgtype) for r in (ra, rb))
        if len(sa) and len(sb) and (sa >= 0).all() and (sb >= 0).all():
            ma, mb = (sorted((int(t), c) for t, c in zip(st, content(r), strict=True) if t <= last)
                      for st, r in ((sa, ra), (sb, rb)))
            if ma != mb:
                first = next((i for i, (x, y) in enumerate(zip(ma, mb, strict=False)) if x != y),
                             min(len(ma), len(mb)))
                problems.append(f'{n}: message {first} differs ({len(ma)} and {len(mb)} up to the last '
                                'common period)')
            continue
        ca, cb = content(ra), content(rb)
        first = next((i for i, (x, y) in enumerate(zip(ca, cb, strict=False)) if x != y), None)
        per_period = max(1, round(len(ca) / max(len(raws[a.path]['/clock']), 1)))
        if first is not None:
            problems.append(f'{n}: message {first} differs')
        elif abs(len(ca) - len(cb)) > per_period + 1:
            problems.append(f'{n}: {len(ca)} messages recorded, {len(cb)} replayed')
    return problems


def _last_stamp(clocks, bag) -> int:
    """The stamp (ns) of the run's last complete period: the one before its last /clock."""
    stamps = np.sort(stamps_ns(clocks.buf, clocks.starts, clocks.lengths, 'rosgraph_msgs/msg/Clock'))
    if len(stamps) < 2:
        raise BagError(bag.path, 'fewer than two /clock messages: cannot tell how long the run was')
    return int(stamps[-2])
