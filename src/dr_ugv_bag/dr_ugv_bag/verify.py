"""Is a run's bag complete? Checks from the bag alone, before any figure is computed from it.

A dr-ugv run bag carries, in its custom data, the fast period (``period_ns``), the topics that have one
message per period (``period_topics``) and the nodes that report what they published (``publishers``); on
``/publish_counts`` each node's count of messages per topic, on ``/run_outcome`` how the run ended. The bag
is complete when:

* the run ended in order (a goal or the duration limit), not aborted;
* every per-period topic has every period from the first to the last exactly once, all ending together;
* the samples agree with the schedule: ``/sensor/pose`` and ``/sensor/wheel_speeds`` on exactly the
  periods ``/sensor/schedule`` marks ``sample``, a ``/wheel_speed_ref`` for each pose, the planner's
  feedback (``/pursuit/tracking``, ``/pursuit/lookahead_point``) only on pose periods;
* every reporting node reported, and each topic holds exactly as many messages as were published on it;
* metadata.yaml counts what the file holds.

The MCAP checks (chunk CRCs, chunk headers against the summary's chunk index, message indexes) are made
by the bag reader while reading: damage there is a CorruptBagError. No ROS import.
"""
from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass

import numpy as np

from dr_ugv_bag import Bag, RawMessages
from dr_ugv_bag.stamps import cdr_string, diagnostic_status, stamps_ns
from dr_ugv_bag.types import typestore
from dr_ugv_ros.interfaces import PUBLISH_COUNTS, RUN_OUTCOME, canonical

__all__ = ['Verdict', 'verify', 'needed_topics', 'PUBLISH_COUNTS', 'RUN_OUTCOME', 'period_ranges',
           'publish_reports', 'published_totals', 'count_mismatches']

SCHEDULE, POSE, SPEEDS, REF = '/sensor/schedule', '/sensor/pose', '/sensor/wheel_speeds', '/wheel_speed_ref'
FEEDBACK = ('/pursuit/tracking', '/pursuit/lookahead_point')


@dataclass(frozen=True)
class Verdict:
    """``complete`` when ``defects`` is empty; ``outcome`` as /run_outcome says (None: not said);
    ``stamps``: the stamps (ns, -1: none) of the messages of each checked topic, in file order."""

    defects: tuple[str, ...]
    outcome: str | None
    stamps: Mapping[str, np.ndarray]

    @property
    def complete(self) -> bool:
        return not self.defects


def needed_topics(bag: Bag) -> list[str]:
    """The topics :func:`verify` reads (those the bag has)."""
    period = [t for t in bag.custom_data.get('period_topics', '').split(',') if t]
    wanted = [*period, SCHEDULE, POSE, SPEEDS, REF, *FEEDBACK, PUBLISH_COUNTS, RUN_OUTCOME]
    return [t for t in dict.fromkeys(wanted) if t in bag.topics]


def period_ranges(ks: np.ndarray, most: int = 3) -> str:
    """'3–7, 12, 20–25 (+2 more ranges)' for sorted distinct periods."""
    if not len(ks):
        return ''
    cut = np.flatnonzero(np.diff(ks) != 1) + 1
    parts = [f'{r[0]}–{r[-1]}' if len(r) > 1 else f'{r[0]}' for r in np.split(ks, cut)]
    return ', '.join(parts[:most]) + (f' (+{len(parts) - most} more ranges)' if len(parts) > most else '')


def verify(bag: Bag, raw: Mapping[str, RawMessages]) -> Verdict:
    """Check a bag (``raw``: at least the :func:`needed_topics`, as bag.read_raw gives them)."""
    defects: list[str] = []
    stamps = {t: stamps_ns(r.buf, r.starts, r.lengths, bag.topics[t].msgtype) for t, r in raw.items()}
    counts = {t: len(r) for t, r in raw.items()}
    for t, n in counts.items():
        if bag.topics[t].message_count != n:
            defects.append(f'{t}: metadata.yaml counts {bag.topics[t].message_count} messages, the file '
                           f'holds {n}')
    period_ns = _period_ns(bag.custom_data.get('period_ns', ''), defects)
    period_topics = [t for t in bag.custom_data.get('period_topics', '').split(',') if t]
    publishers = [n for n in bag.custom_data.get('publishers', '').split(',') if n]
    if not period_ns or not period_topics or not publishers:
        defects.append('no run-integrity record in the custom data (period_ns, period_topics, publishers): '
                       'not recorded by a dr-ugv run that proves its completeness')
        return Verdict(tuple(defects), None, stamps)
    outcome = _outcome(raw.get(RUN_OUTCOME), defects)
    periods = {t: _periods(t, stamps.get(t), period_ns, defects) for t in period_topics}
    _check_periods(periods, defects)
    if SCHEDULE in raw:
        _check_samples(raw[SCHEDULE], stamps, period_ns, defects)
    _check_counts(raw.get(PUBLISH_COUNTS), publishers, counts, bag, defects)
    return Verdict(tuple(defects), outcome, stamps)


def _outcome(raw: RawMessages | None, defects: list[str]) -> str | None:
    if raw is None or not len(raw):
        defects.append('no run outcome: the run did not end in order')
        return None
    values = diagnostic_status(raw.message(len(raw) - 1))['values']
    outcome = str(values.get('outcome', ''))
    if outcome == 'aborted':
        defects.append(f'run aborted: {values.get("error", "")}')
    elif outcome not in ('goal', 'duration_limit'):
        defects.append(f'run outcome {outcome!r} is not goal, duration_limit or aborted')
    return outcome


MAX_PERIOD_NS = 3600 * 10**9        # the longest period a run may have (limits.PERIOD_S is far below)


def _period_ns(text: str, defects: list[str]) -> int:
    """The custom data's fast period, a whole number of ns in (0, MAX_PERIOD_NS]; 0 (and a defect) else."""
    if not text:
        return 0
    if len(text) > len(str(MAX_PERIOD_NS)) or not text.isdigit() or not 0 < int(text) <= MAX_PERIOD_NS:
        defects.append(f'custom data period_ns: {text[:40]!r} is not a whole number of ns in '
                       f'(0, {MAX_PERIOD_NS}]')
        return 0
    return int(text)


def _periods(topic: str, stamps: np.ndarray | None, period_ns: int, defects: list[str]) -> np.ndarray:
    """The periods of a per-period topic's messages (sorted), with a defect for each kind of fault."""
    if stamps is None or not len(stamps):
        defects.append(f'{topic}: no message')
        return np.zeros(0, np.int64)
    k = (stamps + period_ns // 2) // period_ns
    bad = (stamps < 0) | (np.abs(stamps - k * period_ns) > 1000)
    if bad.any():
        defects.append(f'{topic}: {int(bad.sum())} messages without a stamp on the period grid')
    k = np.sort(k[~bad])
    repeated = np.unique(k[1:][np.diff(k) == 0])
    if len(repeated):
        defects.append(f'{topic}: periods {period_ranges(repeated)} recorded more than once')
    return np.unique(k)


def _check_periods(periods: dict[str, np.ndarray], defects: list[str]) -> None:
    present = [k for k in periods.values() if len(k)]
    if not present:
        return
    first, last = min(int(k[0]) for k in present), max(int(k[-1]) for k in present)
    for topic, k in periods.items():
        if not len(k):
            continue
        missing = np.setdiff1d(np.arange(first, last + 1), k)
        if len(missing):
            defects.append(f'{topic}: {len(missing)} of periods {first}–{last} missing '
                           f'({period_ranges(missing)})')


def _check_samples(schedule: RawMessages, stamps: Mapping[str, np.ndarray], period_ns: int,
                   defects: list[str]) -> None:
    sample = np.array([_source(schedule, i) == 'sample' for i in range(len(schedule))], dtype=bool)
    expected = np.unique(stamps[SCHEDULE][sample])
    poses = np.unique(stamps.get(POSE, np.zeros(0, np.int64)))
    for topic, want in ((POSE, expected), (SPEEDS, expected), (REF, poses)):
        got = stamps.get(topic, np.zeros(0, np.int64))
        if len(got) != len(want) or not np.array_equal(np.sort(got), want):
            extra, lacking = np.setdiff1d(got, want), np.setdiff1d(want, got)
            text = f'{topic}: {len(got)} messages where {len(want)} are due'
            if len(lacking):
                text += f'; lacking periods {period_ranges(lacking // period_ns)}'
            if len(extra):
                text += f'; unexpected periods {period_ranges(extra // period_ns)}'
            defects.append(text)
    for topic in FEEDBACK:
        got = stamps.get(topic)
        if got is not None and len(np.setdiff1d(got, poses)):
            defects.append(f'{topic}: messages on periods without a pose')


def _source(schedule: RawMessages, i: int) -> str:
    """The ``source`` of a TimeReference: header (stamp, frame_id), time_ref, then the source string."""
    d = schedule.message(i)
    end, _ = cdr_string(d, 12)
    end += -(end - 4) % 4 + 8
    return cdr_string(d, end)[1]


def publish_reports(raw: RawMessages | None, namespace: str = '') -> dict[str, dict[str, int]]:
    """Each node's /publish_counts report: node -> topic -> messages published (ValueError: a bad count);
    the topics by the interface table's names (a node under ``namespace`` reports its resolved ones)."""
    reports: dict[str, dict[str, int]] = {}
    store = typestore()
    for i in range(len(raw) if raw is not None else 0):
        msg = store.deserialize_cdr(bytes(raw.message(i)), 'diagnostic_msgs/msg/DiagnosticArray')
        for status in msg.status:
            try:
                reports[status.name] = {canonical(v.key, namespace): int(v.value) for v in status.values}
            except ValueError:
                raise ValueError(f'{PUBLISH_COUNTS}: a count of {status.name} is not an integer') from None
    return reports


def published_totals(reports: Mapping[str, Mapping[str, int]]) -> dict[str, int]:
    """Messages published per topic, over every report."""
    published: dict[str, int] = {}
    for report in reports.values():
        for topic, n in report.items():
            published[topic] = published.get(topic, 0) + n
    return published


def count_mismatches(reports: Mapping[str, Mapping[str, int]], recorded: Mapping[str, int],
                     every_node_reported: bool, topics: Collection[str] | None = None) -> list[str]:
    """Topics (of ``topics``, default all) whose ``recorded`` count is not what the ``reports`` say was
    published. With a node unaccounted for, more recorded than reported is its messages; fewer is a loss.
    The recorder's check at close and the bag's verification are this one rule."""
    out = []
    for topic, n in sorted(published_totals(reports).items()):
        held = recorded.get(topic, 0)
        if (topics is None or topic in topics) and (held < n or (held > n and every_node_reported)):
            out.append(f'{topic}: {n} messages published, {held} recorded')
    return out


def _check_counts(raw: RawMessages | None, publishers: list[str], counts: dict[str, int], bag: Bag,
                  defects: list[str]) -> None:
    try:
        reports = publish_reports(raw, bag.namespace)
    except ValueError as exc:
        defects.append(str(exc))
        return
    missing = [n for n in publishers if n not in reports]
    if missing:
        defects.append(f'no publish counts from {", ".join(missing)}')
    held = {**{t: info.message_count for t, info in bag.topics.items()}, **counts}
    defects += count_mismatches(reports, held, not missing)
