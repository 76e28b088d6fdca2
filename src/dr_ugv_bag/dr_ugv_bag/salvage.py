"""Salvage: every intact chunk of a bag whose writer died or whose file is damaged, into a valid bag."""
from __future__ import annotations

import os
import shutil
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from dr_ugv_bag.errors import BagMissingError, CorruptBagError, NotABagError
from dr_ugv_bag.metadata import offered_qos
from dr_ugv_bag.records import (
    CHANNEL,
    CHUNK,
    CUT,
    DATA_END,
    FOOTER,
    FOOTER_LEN,
    MAGIC,
    MESSAGE,
    METADATA,
    MSG_FIELDS,
    SCHEMA,
    chunk_bounds,
    decompress,
    next_chunk,
    read_map,
    read_str,
    records,
)
from dr_ugv_bag.stamps import stamp_ns
from dr_ugv_bag.writer import BagWriter
from dr_ugv_base.yamlio import load

__all__ = ['SalvageResult', 'salvage']


@dataclass(frozen=True)
class SalvageResult:
    """Outcome of :func:`salvage`: messages saved per topic, the new bag folder, the byte spans skipped as
    damaged or cut (start, end), and the periods of the per-period topics that are not in the new bag
    (between the first and the last period it holds; needs the run's ``period_ns`` and ``period_topics``
    custom data)."""

    messages_saved: int
    bag: Path
    per_topic: dict[str, int] = field(default_factory=dict)
    damaged: tuple[tuple[int, int], ...] = ()
    lost_periods: tuple[int, ...] = ()
    crashed_file: Path | None = None

    @property
    def bytes_lost(self) -> int:
        return sum(e - b for b, e in self.damaged)


def salvage(bag: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> SalvageResult:
    """Recover every intact chunk of a bag whose writer died (no summary, no metadata.yaml, cut chunk) or
    whose file is damaged.

    ``bag`` is the bag folder (or its .mcap file). Records are read linearly; at a cut or corrupt record
    (a chunk whose CRC fails, a length past the end) the scan skips to the next valid chunk, so every
    intact chunk is kept; topics, types, QoS and custom data come from the schema, channel and
    ``rosbag2`` metadata records (and from the summary, where it is intact). With ``out`` the new bag is
    written there and the input is untouched; without it the damaged file is renamed ``*.mcap.crashed``
    in the folder and the folder becomes a valid bag.
    """
    src = Path(bag)
    if not src.exists():
        raise BagMissingError(src, 'no such file or directory')
    mcaps = sorted(src.glob('*.mcap')) if src.is_dir() else [src]
    if len(mcaps) != 1:
        raise NotABagError(src, f'{len(mcaps)} .mcap files; salvage needs exactly one')
    f = mcaps[0]
    buf = f.read_bytes()
    if buf[:len(MAGIC)] != MAGIC:
        raise CorruptBagError(f, 'not an MCAP file (bad magic)')
    scan = _Salvager()
    damaged = scan.run(buf)
    if out is None and src.is_dir():
        target, crashed = src, f.with_name(f.name + '.crashed')
    else:
        target, crashed = (Path(out) if out is not None else f.with_name(f.stem + '_salvaged')), None
        if target.exists() and (not target.is_dir() or any(target.iterdir())):
            raise NotABagError(target, 'bag folder exists and is not empty')
    # written beside the target and moved there whole: a salvage that fails leaves nothing half-written
    staging = target.with_name(f'.{target.name}.salvage-{os.getpid()}')
    try:
        per_topic = _write(scan, staging, f.name if crashed else None)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    if crashed is not None:
        f.replace(crashed)
        (src / 'metadata.yaml').unlink(missing_ok=True)
        for item in staging.iterdir():
            item.replace(target / item.name)
        staging.rmdir()
    else:
        staging.rename(target)
    return SalvageResult(sum(per_topic.values()), target, per_topic, tuple(damaged), scan.lost_periods(),
                         crashed)


def _write(scan: _Salvager, staging: Path, mcap_name: str | None) -> dict[str, int]:
    """The bag of what ``scan`` recovered, into ``staging``; the messages written per topic."""
    per_topic: dict[str, int] = {}
    with BagWriter(staging, custom_data=scan.custom, mcap_name=mcap_name) as w:
        channel_topic: dict[int, str] = {}
        for cid, (topic, sid, meta) in scan.channels.items():
            if topic in per_topic:
                continue
            name, msgdef = scan.schemas.get(sid, ('', ''))
            qos = _qos(meta.get('offered_qos_profiles', ''))
            w.add_topic(topic, name, qos, msgdef=msgdef, rihs01=meta.get('topic_type_hash', ''))
            per_topic[topic] = 0
            channel_topic[cid] = topic
        for cid, log_time, which, b, e in scan.messages:
            topic = channel_topic.get(cid)
            if topic is not None:
                w.write(topic, log_time, scan.bufs[which][b:e])
                per_topic[topic] += 1
    return per_topic


def _qos(text: str) -> tuple:
    """A channel's offered QoS as recorded, or none where its record is damaged (the messages still count)."""
    try:
        return offered_qos(text)
    except ValueError:
        return ()


def _metadata(text: str) -> dict:
    """The rosbag2 metadata record of a damaged file: what of it reads as a mapping, else nothing (the
    salvage goes on without its custom data rather than stop)."""
    try:
        meta = load(text)
    except yaml.YAMLError:
        return {}
    return meta if isinstance(meta, dict) else {}


class _Salvager:
    """Linear record scan of a possibly cut MCAP file; keeps schemas, channels, messages, custom data."""

    def __init__(self) -> None:
        self.schemas: dict[int, tuple[str, str]] = {}
        self.channels: dict[int, tuple[str, int, dict[str, str]]] = {}
        self.custom: dict[str, str] = {}
        self.messages: list[tuple[int, int, int, int, int]] = []  # channel, log time, buffer, start, end
        self.bufs: list[bytes] = []

    def run(self, buf: bytes) -> list[tuple[int, int]]:
        """Scan ``buf``, skipping damaged spans to the next valid chunk; return the spans skipped."""
        self.bufs.append(buf)
        self._summary(buf)
        damaged: list[tuple[int, int]] = []
        p = len(MAGIC)
        while p < len(buf):
            try:
                op, b, e = next(records(buf, p, len(buf)))
                if op == CHUNK:
                    self._take_chunk(buf, b, e)
                elif op in (SCHEMA, CHANNEL, MESSAGE, METADATA):
                    self._take(buf, 0, p, e)
            except CUT:
                resume = next_chunk(buf, p + 1)
                damaged.append((p, resume if resume is not None else len(buf)))
                if resume is None:
                    break
                p = resume
                continue
            p = e
            if op in (DATA_END, FOOTER):
                break
        return damaged

    def _summary(self, buf: bytes) -> None:
        """Schemas and channels of an intact summary section (a damaged chunk may have held them)."""
        try:
            start = struct.unpack_from('<Q', buf, len(buf) - FOOTER_LEN + 9)[0]
            if buf[-len(MAGIC):] == MAGIC and 0 < start < len(buf) - FOOTER_LEN:
                for op, b, e in records(buf, start, len(buf) - FOOTER_LEN):
                    if op in (SCHEMA, CHANNEL):
                        self._take(buf, 0, b - 9, e)
        except CUT:
            pass

    def _take_chunk(self, buf: bytes, b: int, e: int) -> None:
        crc = struct.unpack_from('<I', buf, b + 24)[0]
        compression, rb, re_, size = chunk_bounds(buf, b, e)
        recs = decompress(compression, memoryview(buf)[rb:re_], size)
        if crc and zlib.crc32(recs) != crc:
            raise ValueError('chunk CRC mismatch')
        n_messages = len(self.messages)
        try:
            self._take(recs, len(self.bufs), 0, len(recs))
        except CUT:
            del self.messages[n_messages:]
            raise
        self.bufs.append(recs)

    def lost_periods(self) -> tuple[int, ...]:
        """Periods missing on some per-period topic between the first and last period kept on any."""
        period_ns = int(self.custom.get('period_ns', '0') or 0)
        wanted = {t for t in self.custom.get('period_topics', '').split(',') if t}
        topics = {cid: (t, self.schemas.get(sid, ('', ''))[0]) for cid, (t, sid, _) in self.channels.items()
                  if t in wanted}
        if not period_ns or not topics:
            return ()
        held: dict[str, set[int]] = {t: set() for t, _ in topics.values()}
        for cid, _, which, b, e in self.messages:
            if cid in topics:
                topic, msgtype = topics[cid]
                ns = stamp_ns(msgtype, self.bufs[which][b:e])
                if ns is not None:
                    held[topic].add((ns + period_ns // 2) // period_ns)
        every = set().union(*held.values())
        if not every:
            return ()
        span = set(range(min(every), max(every) + 1))
        return tuple(sorted(set().union(*(span - ks for ks in held.values()))))

    def _take(self, recs: bytes, which: int, p: int, end: int) -> None:
        for op, b, e in records(recs, p, end):
            if op == SCHEMA:
                sid = struct.unpack_from('<H', recs, b)[0]
                name, q = read_str(recs, b + 2)
                _, q = read_str(recs, q)
                (n,) = struct.unpack_from('<I', recs, q)
                self.schemas[sid] = (name, recs[q + 4:q + 4 + n].decode('utf-8'))
            elif op == CHANNEL:
                cid, sid = struct.unpack_from('<HH', recs, b)
                topic, q = read_str(recs, b + 4)
                _, q = read_str(recs, q)
                self.channels[cid] = (topic, sid, read_map(recs, q)[0])
            elif op == MESSAGE:
                cid, _, log_time = struct.unpack_from('<HIQ', recs, b)
                self.messages.append((cid, log_time, which, b + MSG_FIELDS, e))
            elif op == METADATA:
                name, q = read_str(recs, b)
                if name == 'rosbag2':
                    meta = _metadata(read_map(recs, q)[0].get('serialized_metadata', ''))
                    self.custom.update({str(k): str(v) for k, v in (meta.get('custom_data') or {}).items()})
