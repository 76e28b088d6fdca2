"""Reading a bag: :func:`open_bag` validates it, :func:`read_raw` returns the raw CDR of chosen topics
through the message indexes, checking CRCs, the chunk index and the indexes on the way."""
from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from dr_ugv_bag.errors import BagMissingError, CorruptBagError, MissingTopicError, NotABagError
from dr_ugv_bag.metadata import Bag, TopicInfo, offered_qos
from dr_ugv_bag.records import (
    CHANNEL,
    CHUNK,
    CHUNK_INDEX,
    DATA_END,
    FOOTER,
    FOOTER_LEN,
    MAGIC,
    MESSAGE,
    MESSAGE_INDEX,
    MSG_FIELDS,
    MSG_HEAD,
    chunk_bounds,
    decompress,
    read_str,
    records,
)
from dr_ugv_base.yamlio import read_file
from dr_ugv_ros.interfaces import canonical

__all__ = ['RawMessages', 'open_bag', 'read_raw']



@dataclass
class RawMessages:
    """Raw CDR messages of one topic, in file order.

    ``buf`` is a uint8 array shared by the topics of one :func:`read_raw` call; message i is
    ``buf[starts[i]:starts[i] + lengths[i]]`` received at ``log_time_ns[i]``.
    """

    buf: np.ndarray
    starts: np.ndarray
    lengths: np.ndarray
    log_time_ns: np.ndarray

    def __len__(self) -> int:
        return len(self.starts)

    def take(self, idx: np.ndarray) -> RawMessages:
        """The messages at the given indexes (same shared buffer)."""
        return RawMessages(self.buf, self.starts[idx], self.lengths[idx], self.log_time_ns[idx])

    def message(self, i: int) -> memoryview:
        """The CDR bytes of message i (a view into ``buf``)."""
        s = int(self.starts[i])
        return memoryview(self.buf)[s:s + int(self.lengths[i])]


def open_bag(path: str | os.PathLike[str]) -> Bag:
    """Validate a rosbag2 MCAP bag folder and return its description.

    Raises :class:`BagMissingError`, :class:`NotABagError` or :class:`CorruptBagError` (one-line message).
    """
    path = Path(path)
    if not path.exists():
        raise BagMissingError(path, 'no such file or directory')
    if not path.is_dir():
        raise NotABagError(path, 'not a rosbag2 bag (a bag is a folder with metadata.yaml and an .mcap file)')
    meta_path = path / 'metadata.yaml'
    if not meta_path.exists():
        hint = ' (it holds an .mcap: a killed recording? try `dr-ugv bag salvage`)' if any(
            path.glob('*.mcap')) else ''
        raise NotABagError(path, f'not a rosbag2 bag: no metadata.yaml{hint}')
    document = read_file(meta_path, lambda p, _, message: NotABagError(p, message), 'rosbag2 metadata')
    try:
        info = document['rosbag2_bagfile_information']
        storage = info['storage_identifier']
        rel_paths = list(info['relative_file_paths'])
        custom = {str(k): str(v) for k, v in (info.get('custom_data') or {}).items()}
        topics = {}
        for item in info['topics_with_message_count']:
            tm = item['topic_metadata']
            topics[canonical(tm['name'], custom.get('namespace', ''))] = TopicInfo(
                tm['name'], tm['type'], offered_qos(tm.get('offered_qos_profiles')),
                int(item['message_count']), tm.get('type_description_hash', ''))
        count = int(info['message_count'])
        start = int(info['starting_time']['nanoseconds_since_epoch'])
        duration = int(info['duration']['nanoseconds'])
    except (yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise NotABagError(meta_path, f'not rosbag2 metadata ({type(exc).__name__}: {exc})') from None
    if storage != 'mcap':
        raise NotABagError(path, f'storage {storage!r} is not supported (mcap only)')
    files = []
    for rel in rel_paths:
        if not isinstance(rel, str) or Path(rel).name != rel or rel in ('.', '..'):
            raise NotABagError(meta_path, f'relative_file_paths names {rel!r}: not a file of the bag folder')
        f = path / rel
        if not f.is_file():
            raise CorruptBagError(f, 'data file listed in metadata.yaml is missing')
        _check_mcap(f)
        files.append(f)
    return Bag(path, tuple(files), topics, custom, count, start, duration)


def _check_mcap(f: Path) -> None:
    """Check MCAP magic at both ends and a readable footer (a killed writer leaves no footer)."""
    size = f.stat().st_size
    with f.open('rb') as fh:
        head = fh.read(len(MAGIC))
        if head != MAGIC:
            raise CorruptBagError(f, 'not an MCAP file (bad magic)')
        if size < len(MAGIC) * 2 + FOOTER_LEN:
            raise CorruptBagError(f, f'truncated MCAP ({size} bytes, no footer); try `dr-ugv bag salvage`')
        fh.seek(size - FOOTER_LEN)
        tail = fh.read(FOOTER_LEN)
    if tail[-len(MAGIC):] != MAGIC or tail[0] != FOOTER:
        raise CorruptBagError(f, 'truncated MCAP (no footer: writer killed?); try `dr-ugv bag salvage`')


def _summary_channels(buf: bytes, f: Path) -> dict[int, str]:
    """Channel id -> topic from the summary section (empty if the file has no summary)."""
    summary_start = struct.unpack_from('<Q', buf, len(buf) - FOOTER_LEN + 9)[0]
    out: dict[int, str] = {}
    if summary_start == 0:
        return out
    if summary_start > len(buf) - FOOTER_LEN:
        raise CorruptBagError(f, 'corrupt MCAP footer (summary offset past end of file)')
    for op, b, _ in records(buf, summary_start, len(buf) - FOOTER_LEN):
        if op == CHANNEL:
            out[struct.unpack_from('<H', buf, b)[0]] = read_str(buf, b + 4)[0]
    return out


def _check_integrity(buf: bytes, f: Path) -> None:
    """The checks of a file's bytes that its reading does not make: the summary CRC of the footer, every
    chunk's CRC, every chunk header against its entry in the summary's chunk index. Raises ValueError,
    EOFError or struct.error (read_raw makes them a CorruptBagError naming the file)."""
    footer = len(buf) - FOOTER_LEN
    summary_start, _, summary_crc = struct.unpack_from('<QQI', buf, footer + 9)
    summary = memoryview(buf)[summary_start:footer + 25]
    if summary_start and summary_crc and zlib.crc32(summary) != summary_crc:
        raise ValueError('summary CRC mismatch')
    index = {}
    for op, b, _ in records(buf, summary_start, footer) if summary_start else ():
        if op == CHUNK_INDEX:
            start, end, offset, length = struct.unpack_from('<QQQQ', buf, b)
            (n,) = struct.unpack_from('<I', buf, b + 32)
            compression, p = read_str(buf, b + 36 + n + 8)
            compressed, uncompressed = struct.unpack_from('<QQ', buf, p)
            index[offset] = (length, start, end, uncompressed, compression, compressed)
    chunks = 0
    for op, b, e in records(buf, len(MAGIC), summary_start or footer):
        if op == DATA_END:
            break
        if op != CHUNK:
            continue
        chunks += 1
        start, end, uncompressed, crc = struct.unpack_from('<QQQI', buf, b)
        compression, rb, re_, _ = chunk_bounds(buf, b, e)
        if index and index.get(b - 9) != (e - b + 9, start, end, uncompressed, compression, re_ - rb):
            raise ValueError(f'the chunk at byte {b - 9} does not match its entry in the chunk index')
        if crc and zlib.crc32(decompress(compression, memoryview(buf)[rb:re_], uncompressed)) != crc:
            raise ValueError(f'CRC mismatch in the chunk at byte {b - 9}')
    if index and chunks != len(index):
        raise ValueError(f'{chunks} chunks, the chunk index lists {len(index)}')


def read_raw(bag: Bag, topics: Iterable[str]) -> dict[str, RawMessages]:
    """Raw CDR bytes and receive times (ns) of the given topics (all present in ``bag.topics``).

    Uses the message indexes after each chunk to locate the wanted messages without parsing the others;
    chunks without message indexes (other writers) are scanned record by record.
    """
    missing = set(topics) - bag.topics.keys()
    if missing:
        raise MissingTopicError(bag.path, f'no topic {", ".join(sorted(missing))} in the bag')
    in_file = {bag.topics[t].name: t for t in topics}     # the file's names (under the bag's namespace)
    wanted_topics = set(in_file)
    pieces: list[bytes] = []
    collected: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {t: [] for t in wanted_topics}
    offset_base = 0
    for f in bag.files:
        buf = f.read_bytes()
        try:
            base = offset_base
            pieces.append(buf)
            offset_base += len(buf)
            extra = _scan_file(buf, f, wanted_topics, base, collected)
            for chunk_bytes in extra:
                pieces.append(chunk_bytes)
                offset_base += len(chunk_bytes)
        except EOFError as exc:
            raise CorruptBagError(f, f'corrupt MCAP data: the record at byte {exc.args[0]} is cut or its '
                                     'length is corrupt') from None
        except (struct.error, ValueError, IndexError) as exc:
            raise CorruptBagError(f, f'corrupt MCAP data: {exc}') from None
    whole = np.frombuffer(pieces[0] if len(pieces) == 1 else b''.join(pieces), dtype=np.uint8)
    out = {}
    for t, parts in collected.items():
        cat = [np.concatenate([p[i] for p in parts]) if parts else np.zeros(0, np.int64) for i in range(3)]
        out[in_file[t]] = RawMessages(whole, cat[0], cat[1], cat[2])
    return out


def _scan_file(
    buf: bytes, f: Path, wanted_topics: set[str], base: int,
    collected: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]],
) -> list[bytes]:
    """Collect (starts, lengths, log times) of wanted messages of one MCAP file; return decompressed chunks.
    Offsets are into the concatenation of all files and decompressed chunks, ``base`` being this file's."""
    _check_integrity(buf, f)
    channels = _summary_channels(buf, f)
    wanted = {c for c, t in channels.items() if t in wanted_topics}
    extra: list[bytes] = []
    extra_base = base + len(buf)
    chunk: tuple[str, int, int, int] | None = None
    indexes: list[tuple[int, int, int]] = []        # (channel, begin, end) of the chunk's message indexes
    indexed: dict[str, list[tuple[np.ndarray, int]]] = {}  # topic -> (log time, offset) pairs, chunk offset

    def records_of(ch: tuple[str, int, int, int]) -> tuple[bytes | memoryview, int]:
        """The chunk's records buffer and its offset in the concatenation."""
        nonlocal extra_base
        compression, rb, re_, size = ch
        if compression == '':
            return memoryview(buf)[rb:re_], base + rb
        data = decompress(compression, memoryview(buf)[rb:re_], size)
        extra.append(data)
        extra_base += len(data)
        return data, extra_base - len(data)

    def finish_chunk() -> None:
        if chunk is None:
            return
        if not indexes or not channels:
            recs, off = records_of(chunk)
            _scan_records(recs, off, 0, len(recs), channels, wanted_topics, wanted, collected)
            return
        selected = [ix for ix in indexes if ix[0] in wanted]
        if not selected:
            return
        recs, off = records_of(chunk)
        for cid, b, e in selected:
            pairs = np.frombuffer(buf, dtype='<u8', count=(e - b - 6) // 8, offset=b + 6).reshape(-1, 2)
            if len(pairs) and int(pairs[:, 1].max()) + MSG_HEAD > len(recs):
                raise ValueError('message index points outside its chunk')
            indexed.setdefault(channels[cid], []).append((pairs, off))

    summary_start = struct.unpack_from('<Q', buf, len(buf) - FOOTER_LEN + 9)[0] or len(buf) - FOOTER_LEN
    for op, b, e in records(buf, len(MAGIC), summary_start):
        if op == MESSAGE_INDEX and chunk is not None:
            indexes.append((struct.unpack_from('<H', buf, b)[0], b, e))
            continue
        finish_chunk()
        chunk, indexes = None, []
        if op == CHUNK:
            chunk = chunk_bounds(buf, b, e)
        elif op in (CHANNEL, MESSAGE):
            _scan_records(buf, base, b - 9, e, channels, wanted_topics, wanted, collected)
        elif op == DATA_END:
            break
    finish_chunk()
    if indexed:
        _collect_indexed(buf + b''.join(extra) if extra else buf, base, indexed, channels, collected)
    return extra


def _collect_indexed(whole_buf: bytes, base: int, indexed: dict[str, list[tuple[np.ndarray, int]]],
                     channels: dict[int, str],
                     collected: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]]) -> None:
    """The messages the chunks' message indexes point at, each checked to be a message record of the
    index's channel and log time; ``whole_buf``: the file and its decompressed chunks, as offsets count."""
    whole = np.frombuffer(whole_buf, dtype=np.uint8)
    for topic, parts in indexed.items():
        at = np.concatenate([p[:, 1].astype(np.int64) + (off - base) for p, off in parts])
        if np.any(whole[at] != MESSAGE):
            raise ValueError('message index does not point at a message record')
        fields = whole[at[:, None] + np.arange(9, 23)]
        channel = np.ascontiguousarray(fields[:, :2]).view('<u2').ravel()
        logged = np.ascontiguousarray(fields[:, 6:14]).view('<u8').ravel().astype(np.int64)
        ids = [c for c, t in channels.items() if t == topic]
        if not np.isin(channel, ids).all() or np.any(logged != np.concatenate(
                [p[:, 0] for p, _ in parts]).astype(np.int64)):
            raise ValueError('message index does not match the messages it points at')
        length = whole[at[:, None] + np.arange(1, 9)].view('<u8').ravel().astype(np.int64)
        log_time = np.concatenate([p[:, 0] for p, _ in parts]).astype(np.int64)
        collected[topic].append((at + base + MSG_HEAD, length - MSG_FIELDS, log_time))


def _scan_records(
    recs: bytes | memoryview, off: int, p: int, end: int, channels: dict[int, str], wanted_topics: set[str],
    wanted: set[int], collected: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]],
) -> None:
    """Record-by-record scan of ``recs[p:end]`` (a chunk's records or one top-level record)."""
    starts: dict[int, list[int]] = {}
    lens: dict[int, list[int]] = {}
    times: dict[int, list[int]] = {}
    for op, b, e in records(recs, p, end):
        if op == CHANNEL:
            cid = struct.unpack_from('<H', recs, b)[0]
            channels[cid] = read_str(recs, b + 4)[0]
            if channels[cid] in wanted_topics:
                wanted.add(cid)
        elif op == MESSAGE:
            cid, _, log_time = struct.unpack_from('<HIQ', recs, b)
            if cid in wanted:
                starts.setdefault(cid, []).append(off + b + MSG_FIELDS)
                lens.setdefault(cid, []).append(e - b - MSG_FIELDS)
                times.setdefault(cid, []).append(log_time)
    for cid in starts:
        collected[channels[cid]].append(
            (np.array(starts[cid], np.int64), np.array(lens[cid], np.int64), np.array(times[cid], np.int64)))
