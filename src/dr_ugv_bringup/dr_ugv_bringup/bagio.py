"""rosbag2 bags on MCAP: write, open, read raw messages fast, salvage after a hard kill.

A bag is a folder ``<bag>/`` with ``metadata.yaml`` (rosbag2 version 9, storage ``mcap``) and one
``<bag>/<bag>_0.mcap``. It opens in rosbags' ``AnyReader`` (Jazzy type store) and in mcap's reader
with mcap-ros2-support.

Writer choice: the ``mcap`` package's ``Writer`` plus our own ``metadata.yaml``, not rosbags'
``rosbag2.Writer``. The latter fixes its chunk size at 1 MiB and has no flush, so a kill loses up to a
megabyte (about a minute of this robot's topics). ``mcap.Writer.flush()`` closes the chunk in progress
and hands it to the OS, which lets us bound the chunk both in bytes and in time. We also write
rosbag2's ``rosbag2`` metadata record (custom data, distro) right after the MCAP header, so that
:func:`salvage` recovers the custom data of a bag that never got its ``metadata.yaml``. The same
:func:`_metadata` function writes the ``metadata.yaml`` of a closed bag and of a salvaged one.

Crash behaviour: each chunk reaches the file in one ``write`` followed by a flush, as soon as it holds
``chunk_size`` bytes (default 64 KiB) or has been open ``chunk_duration_ns`` of wall time (default 1 s),
whichever comes first. A SIGKILL therefore loses at most the chunk in progress: at most 64 KiB or 1 s
of messages (the full dr-ugv topic set is about 20 kB/s at T = 0.1 s). Surviving a power cut also needs
``fsync=True`` (one ``os.fsync`` per chunk). The chunk trigger is checked on each :meth:`BagWriter.write`;
a recorder whose topics may go quiet should call :meth:`BagWriter.flush` on a timer.

Reading: :func:`open_bag` validates a bag and raises a :class:`BagError` subclass whose ``str()`` is one
line naming the path and the reason. :func:`read_raw` returns the raw CDR bytes of chosen topics as
numpy-friendly arrays, walking only the chunk and message-index records (no per-message Python work
for messages of other topics, no deserialization).
"""
from __future__ import annotations

import os
import struct
import time
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

import numpy as np
import yaml
from mcap.writer import CompressionType, Writer
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.typesys import Stores, get_typestore

from .stamps import stamp_ns

__all__ = [
    'BagError', 'BagMissingError', 'NotABagError', 'CorruptBagError', 'MissingTopicError',
    'IncompleteBagError',
    'TopicInfo', 'Bag', 'RawMessages', 'BagWriter', 'SalvageResult',
    'qos_profile', 'open_bag', 'read_raw', 'salvage',
]

MAGIC = b'\x89MCAP0\r\n'
ROS_DISTRO = 'jazzy'
DEFAULT_CHUNK_SIZE = 64 * 1024
DEFAULT_CHUNK_DURATION_NS = 1_000_000_000

# MCAP record opcodes (mcap specification).
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX = 1, 2, 3, 4, 5, 6, 7
_CHUNK_INDEX, _METADATA, _DATA_END = 0x08, 0x0C, 0x0F
_FOOTER_LEN = 1 + 8 + 20 + len(MAGIC)
_MSG_HEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log and publish time
_MSG_FIELDS = 2 + 4 + 8 + 8
_YAML_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)  # libyaml when available: 10x faster


class BagError(Exception):
    """A bag that cannot be used; ``str()`` is one line: ``<path>: <reason>``."""

    def __init__(self, path: str | os.PathLike[str], reason: str) -> None:
        self.path = Path(path)
        self.reason = ' '.join(str(reason).split())
        super().__init__(f'{self.path}: {self.reason}')


class BagMissingError(BagError):
    """The path does not exist."""


class NotABagError(BagError):
    """The path exists but is not a rosbag2 bag on MCAP (no or bad metadata.yaml, wrong storage)."""


class CorruptBagError(BagError):
    """The bag is truncated (writer killed: no MCAP footer) or its MCAP data is corrupt."""


class MissingTopicError(BagError):
    """The bag lacks a topic the analysis needs."""


class IncompleteBagError(BagError):
    """The bag does not prove that it holds the whole run (dr_ugv_bringup.verify lists why)."""


@dataclass(frozen=True)
class TopicInfo:
    """One recorded topic: name, ROS type (``pkg/msg/Type``), offered QoS, message count, RIHS01 hash."""

    name: str
    msgtype: str
    qos: tuple[Qos, ...] = ()
    message_count: int = 0
    rihs01: str = ''


@dataclass(frozen=True)
class Bag:
    """A validated bag: folder, its MCAP files, topics, custom data, time span (ns)."""

    path: Path
    files: tuple[Path, ...]
    topics: dict[str, TopicInfo]
    custom_data: dict[str, str]
    message_count: int
    start_ns: int
    duration_ns: int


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


def qos_profile(
    depth: int = 10, *, reliability: str = 'reliable', durability: str = 'volatile',
    history: str = 'keep_last',
) -> Qos:
    """A QoS profile from its rosbag2 v9 names.

    ``reliable``/``best_effort``, ``volatile``/``transient_local``, ``keep_last``/``keep_all``; deadline,
    lifespan and lease duration are 0 (unspecified), liveliness automatic.
    """
    zero = QosTime(0, 0)
    return Qos(
        QosHistory[history.upper()], depth, QosReliability[reliability.upper()],
        QosDurability[durability.upper()], zero, zero, QosLiveliness.AUTOMATIC, zero, False,
    )


def _qos_yaml(qos: Sequence[Qos]) -> str:
    """The v9 list form of the QoS profiles as a YAML string (MCAP channel metadata, as rosbag2 writes it)."""
    return yaml.safe_dump(dump_qos_v9(list(qos)), sort_keys=False).strip() if qos else ''


def _metadata(
    files: Sequence[tuple[str, int, int, int]], topics: Sequence[TopicInfo], custom_data: Mapping[str, str],
) -> dict:
    """rosbag2 v9 metadata; ``files`` holds (relative path, start ns, duration ns, message count)."""
    start = min((f[1] for f in files if f[3]), default=0)
    end = max((f[1] + f[2] for f in files if f[3]), default=0)
    count = sum(f[3] for f in files)
    return {'rosbag2_bagfile_information': {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': t.name, 'type': t.msgtype, 'serialization_format': 'cdr',
                'offered_qos_profiles': dump_qos_v9(list(t.qos)), 'type_description_hash': t.rihs01},
             'message_count': t.message_count}
            for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f[0] for f in files],
        'files': [{'path': f[0], 'starting_time': {'nanoseconds_since_epoch': f[1]},
                   'duration': {'nanoseconds': f[2]}, 'message_count': f[3]} for f in files],
        'custom_data': dict(custom_data) or None,
        'ros_distro': ROS_DISTRO,
    }}


class BagWriter:
    """Write a rosbag2 v9 bag on MCAP from raw CDR bytes and receive stamps (ns).

    ``path`` is the bag folder; it must not exist or be empty. ``custom_data`` (str -> str) goes into
    ``metadata.yaml`` and into the MCAP ``rosbag2`` metadata record written at open. Use as a context
    manager, or call :meth:`close`; a bag that is never closed can be recovered by :func:`salvage`.
    """

    def __init__(
        self, path: str | os.PathLike[str], *, custom_data: Mapping[str, str] | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE, chunk_duration_ns: int = DEFAULT_CHUNK_DURATION_NS,
        compression: str = 'none', fsync: bool = False, mcap_name: str | None = None,
    ) -> None:
        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise FileExistsError(f'{self.path}: bag folder exists and is not empty')
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.chunk_size = int(chunk_size)
        self.chunk_duration_ns = int(chunk_duration_ns)
        self.fsync = fsync
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / (mcap_name or f'{self.path.name}_0.mcap')
        self._file = self.mcap_path.open('wb')
        self._writer = Writer(
            self._file, chunk_size=2**62, compression=CompressionType[compression.upper()],
        )
        self._writer.start(profile='ros2', library='dr_ugv_bringup.bagio')
        self._writer.add_metadata('rosbag2', {'serialized_metadata': self._serialized_metadata()})
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics: dict[str, TopicInfo] = {}
        self._counts: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._chunk_bytes = 0
        self._chunk_t0: int | None = None
        self._closed = False

    def _serialized_metadata(self) -> str:
        info = _metadata([(self.mcap_path.name, 0, 0, 0)], [], self.custom_data)
        return yaml.safe_dump(info['rosbag2_bagfile_information'], sort_keys=False)

    def add_topic(
        self, name: str, msgtype: str, qos: Sequence[Qos] = (), *, msgdef: str | None = None,
        rihs01: str | None = None,
    ) -> None:
        """Declare a topic with its type (``pkg/msg/Type``) and offered QoS profiles.

        The message definition and RIHS01 hash come from the Jazzy type store unless given.
        Declaring the same topic again with the same type is a no-op.
        """
        if name in self._topics:
            if self._topics[name].msgtype != msgtype:
                raise ValueError(f'{name}: already declared as {self._topics[name].msgtype}, not {msgtype}')
            return
        if msgdef is None or rihs01 is None:
            if msgtype not in self._typestore.types:
                raise ValueError(f'{name}: type {msgtype} not in the Jazzy type store; give msgdef, rihs01')
            msgdef = self._typestore.generate_msgdef(msgtype, ros_version=2)[0]
            rihs01 = self._typestore.hash_rihs01(msgtype)
        if msgtype not in self._schemas:
            encoding = 'ros2idl' if msgdef.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
            self._schemas[msgtype] = self._writer.register_schema(msgtype, encoding, msgdef.encode())
        self._channels[name] = self._writer.register_channel(
            name, 'cdr', self._schemas[msgtype],
            {'offered_qos_profiles': _qos_yaml(qos), 'topic_type_hash': rihs01},
        )
        self._topics[name] = TopicInfo(name, msgtype, tuple(qos), 0, rihs01)
        self._counts[name] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview,
              publish_time_ns: int | None = None) -> None:
        """Append one message: raw CDR ``data`` on a declared topic, logged at ``timestamp_ns`` (ns) and
        published at ``publish_time_ns`` (default: the log time)."""
        if self._closed:
            raise ValueError(f'{self.path}: bag is closed')
        channel = self._channels.get(topic)
        if channel is None:
            raise KeyError(f'{topic}: topic not declared (call add_topic first)')
        seq = self._counts[topic]
        published = timestamp_ns if publish_time_ns is None else publish_time_ns
        self._writer.add_message(channel, timestamp_ns, bytes(data), published, sequence=seq & 0xFFFFFFFF)
        self._counts[topic] = seq + 1
        self._start_ns = timestamp_ns if self._start_ns is None else min(self._start_ns, timestamp_ns)
        self._end_ns = max(self._end_ns, timestamp_ns)
        self._chunk_bytes += len(data) + _MSG_HEAD
        now = time.monotonic_ns()
        if self._chunk_t0 is None:
            self._chunk_t0 = now
        if self._chunk_bytes >= self.chunk_size or now - self._chunk_t0 >= self.chunk_duration_ns:
            self.flush()

    def flush(self) -> None:
        """Close the chunk in progress and hand it to the OS (and to the disk with ``fsync=True``)."""
        if self._chunk_t0 is None:
            return
        self._writer.flush()
        if self.fsync:
            os.fsync(self._file.fileno())
        self._chunk_bytes = 0
        self._chunk_t0 = None

    @property
    def topics(self) -> list[TopicInfo]:
        """The declared topics with their message counts so far."""
        return [TopicInfo(t.name, t.msgtype, t.qos, self._counts[t.name], t.rihs01)
                for t in self._topics.values()]

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(self._counts.values())

    def close(self) -> None:
        """Write the MCAP summary and footer, then ``metadata.yaml``. Idempotent."""
        if self._closed:
            return
        self._closed = True
        start = self._start_ns or 0
        files = [(self.mcap_path.name, start, self._end_ns - start if self._start_ns is not None else 0,
                  self.message_count)]
        meta = _metadata(files, self.topics, self.custom_data)
        self._writer.add_metadata('rosbag2', {
            'serialized_metadata': yaml.safe_dump(meta['rosbag2_bagfile_information'], sort_keys=False)})
        self._writer.finish()
        self._file.close()
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(yaml.safe_dump(meta, sort_keys=False), encoding='utf-8')
        tmp.replace(self.path / 'metadata.yaml')

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None,
    ) -> None:
        self.close()


# --------------------------------------------------------------------------------------------- reading


def _str(buf: bytes | memoryview, p: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', buf, p)
    return bytes(buf[p + 4:p + 4 + n]).decode('utf-8'), p + 4 + n


def _map(buf: bytes | memoryview, p: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from('<I', buf, p)
    end, p, out = p + 4 + n, p + 4, {}
    while p < end:
        k, p = _str(buf, p)
        out[k], p = _str(buf, p)
    return out, end


def _records(buf: bytes | memoryview, p: int, end: int) -> Iterator[tuple[int, int, int]]:
    """(opcode, body start, body end) of each record in ``buf[p:end]``; raises EOFError on a cut record."""
    while p < end:
        if p + 9 > end:
            raise EOFError(p)
        op, n = buf[p], struct.unpack_from('<Q', buf, p + 1)[0]
        body = p + 9
        if body + n > end:
            raise EOFError(p)
        yield op, body, body + n
        p = body + n


def _decompress(compression: str, data: bytes | memoryview, size: int) -> bytes:
    """Chunk records of ``size`` bytes; raises ValueError for an unknown compression or bad data."""
    try:
        if compression == '':
            return bytes(data)
        if compression == 'zstd':
            import zstandard
            return zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=size)
        if compression == 'lz4':
            import lz4.frame
            return lz4.frame.decompress(bytes(data))
    except Exception as exc:  # zstandard.ZstdError, lz4's RuntimeError: a corrupt chunk
        raise ValueError(f'cannot decompress {compression} chunk: {exc}') from None
    raise ValueError(f'unsupported chunk compression {compression!r}')


def _chunk(buf: bytes | memoryview, b: int, e: int) -> tuple[str, int, int, int]:
    """(compression, records start, records end, uncompressed size) of the Chunk record body ``buf[b:e]``."""
    size = struct.unpack_from('<Q', buf, b + 16)[0]
    compression, p = _str(buf, b + 28)
    (n,) = struct.unpack_from('<Q', buf, p)
    if p + 8 + n > e:
        raise EOFError(b - 9)      # the chunk record's start
    return compression, p + 8, p + 8 + n, size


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
    if not meta_path.is_file():
        hint = ' (it holds an .mcap: a killed recording? try `dr-ugv bag salvage`)' if any(
            path.glob('*.mcap')) else ''
        raise NotABagError(path, f'not a rosbag2 bag: no metadata.yaml{hint}')
    try:
        text = meta_path.read_text(encoding='utf-8')
        info = yaml.load(text, Loader=_YAML_LOADER)['rosbag2_bagfile_information']
        storage = info['storage_identifier']
        rel_paths = list(info['relative_file_paths'])
        topics = {}
        for item in info['topics_with_message_count']:
            tm = item['topic_metadata']
            topics[tm['name']] = TopicInfo(
                tm['name'], tm['type'], tuple(parse_qos(tm.get('offered_qos_profiles') or [])),
                int(item['message_count']), tm.get('type_description_hash', ''))
        custom = {str(k): str(v) for k, v in (info.get('custom_data') or {}).items()}
        count = int(info['message_count'])
        start = int(info['starting_time']['nanoseconds_since_epoch'])
        duration = int(info['duration']['nanoseconds'])
    except (yaml.YAMLError, UnicodeDecodeError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise NotABagError(meta_path, f'not rosbag2 metadata ({type(exc).__name__}: {exc})') from None
    if storage != 'mcap':
        raise NotABagError(path, f'storage {storage!r} is not supported (mcap only)')
    files = []
    for rel in rel_paths:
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
        if size < len(MAGIC) * 2 + _FOOTER_LEN:
            raise CorruptBagError(f, f'truncated MCAP ({size} bytes, no footer); try `dr-ugv bag salvage`')
        fh.seek(size - _FOOTER_LEN)
        tail = fh.read(_FOOTER_LEN)
    if tail[-len(MAGIC):] != MAGIC or tail[0] != _FOOTER:
        raise CorruptBagError(f, 'truncated MCAP (no footer: writer killed?); try `dr-ugv bag salvage`')


def _summary_channels(buf: bytes, f: Path) -> dict[int, str]:
    """Channel id -> topic from the summary section (empty if the file has no summary)."""
    summary_start = struct.unpack_from('<Q', buf, len(buf) - _FOOTER_LEN + 9)[0]
    out: dict[int, str] = {}
    if summary_start == 0:
        return out
    if summary_start > len(buf) - _FOOTER_LEN:
        raise CorruptBagError(f, 'corrupt MCAP footer (summary offset past end of file)')
    for op, b, _ in _records(buf, summary_start, len(buf) - _FOOTER_LEN):
        if op == _CHANNEL:
            out[struct.unpack_from('<H', buf, b)[0]] = _str(buf, b + 4)[0]
    return out


def _check_integrity(buf: bytes, f: Path) -> None:
    """The checks of a file's bytes that its reading does not make: the summary CRC of the footer, every
    chunk's CRC, every chunk header against its entry in the summary's chunk index. Raises ValueError,
    EOFError or struct.error (read_raw makes them a CorruptBagError naming the file)."""
    footer = len(buf) - _FOOTER_LEN
    summary_start, _, summary_crc = struct.unpack_from('<QQI', buf, footer + 9)
    summary = memoryview(buf)[summary_start:footer + 25]
    if summary_start and summary_crc and zlib.crc32(summary) != summary_crc:
        raise ValueError('summary CRC mismatch')
    index = {}
    for op, b, _ in _records(buf, summary_start, footer) if summary_start else ():
        if op == _CHUNK_INDEX:
            start, end, offset, length = struct.unpack_from('<QQQQ', buf, b)
            (n,) = struct.unpack_from('<I', buf, b + 32)
            compression, p = _str(buf, b + 36 + n + 8)
            compressed, uncompressed = struct.unpack_from('<QQ', buf, p)
            index[offset] = (length, start, end, uncompressed, compression, compressed)
    chunks = 0
    for op, b, e in _records(buf, len(MAGIC), summary_start or footer):
        if op == _DATA_END:
            break
        if op != _CHUNK:
            continue
        chunks += 1
        start, end, uncompressed, crc = struct.unpack_from('<QQQI', buf, b)
        compression, rb, re_, _ = _chunk(buf, b, e)
        if index and index.get(b - 9) != (e - b + 9, start, end, uncompressed, compression, re_ - rb):
            raise ValueError(f'the chunk at byte {b - 9} does not match its entry in the chunk index')
        if crc and zlib.crc32(_decompress(compression, memoryview(buf)[rb:re_], uncompressed)) != crc:
            raise ValueError(f'CRC mismatch in the chunk at byte {b - 9}')
    if index and chunks != len(index):
        raise ValueError(f'{chunks} chunks, the chunk index lists {len(index)}')


def read_raw(bag: Bag, topics: Iterable[str]) -> dict[str, RawMessages]:
    """Raw CDR bytes and receive times (ns) of the given topics (all present in ``bag.topics``).

    Uses the message indexes after each chunk to locate the wanted messages without parsing the others;
    chunks without message indexes (other writers) are scanned record by record.
    """
    wanted_topics = set(topics)
    missing = wanted_topics - bag.topics.keys()
    if missing:
        raise MissingTopicError(bag.path, f'no topic {", ".join(sorted(missing))} in the bag')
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
        out[t] = RawMessages(whole, cat[0], cat[1], cat[2])
    return out


def _scan_file(
    buf: bytes, f: Path, wanted_topics: set[str], base: int,
    collected: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]],
) -> list[bytes]:
    """Collect (starts, lengths, log times) of wanted messages of one MCAP file; return decompressed chunks.

    Offsets are into the concatenation of all files and decompressed chunks, ``base`` being this file's.
    """
    _check_integrity(buf, f)
    channels = _summary_channels(buf, f)
    wanted = {c for c, t in channels.items() if t in wanted_topics}
    extra: list[bytes] = []
    extra_base = base + len(buf)
    chunk: tuple[str, int, int, int] | None = None
    indexes: list[tuple[int, int, int]] = []
    indexed: dict[str, list[tuple[np.ndarray, int]]] = {}  # topic -> (log time, offset) pairs, chunk offset

    def records_of(ch: tuple[str, int, int, int]) -> tuple[bytes | memoryview, int]:
        """The chunk's records buffer and its offset in the concatenation."""
        nonlocal extra_base
        compression, rb, re_, size = ch
        if compression == '':
            return memoryview(buf)[rb:re_], base + rb
        data = _decompress(compression, memoryview(buf)[rb:re_], size)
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
            if len(pairs) and int(pairs[:, 1].max()) + _MSG_HEAD > len(recs):
                raise ValueError('message index points outside its chunk')
            indexed.setdefault(channels[cid], []).append((pairs, off))

    summary_start = struct.unpack_from('<Q', buf, len(buf) - _FOOTER_LEN + 9)[0] or len(buf) - _FOOTER_LEN
    for op, b, e in _records(buf, len(MAGIC), summary_start):
        if op == _MESSAGE_INDEX and chunk is not None:
            (cid,) = struct.unpack_from('<H', buf, b)
            indexes.append((cid, b, e))
            continue
        finish_chunk()
        chunk, indexes = None, []
        if op == _CHUNK:
            chunk = _chunk(buf, b, e)
        elif op in (_CHANNEL, _MESSAGE):
            _scan_records(buf, base, b - 9, e, channels, wanted_topics, wanted, collected)
        elif op == _DATA_END:
            break
    finish_chunk()
    if indexed:
        whole = np.frombuffer(buf if not extra else buf + b''.join(extra), dtype=np.uint8)
        for topic, parts in indexed.items():
            at = np.concatenate([p[:, 1].astype(np.int64) + (off - base) for p, off in parts])
            if np.any(whole[at] != _MESSAGE):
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
            collected[topic].append((at + base + _MSG_HEAD, length - _MSG_FIELDS, log_time))
    return extra


def _scan_records(
    recs: bytes | memoryview, off: int, p: int, end: int, channels: dict[int, str], wanted_topics: set[str],
    wanted: set[int], collected: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]],
) -> None:
    """Record-by-record scan of ``recs[p:end]`` (a chunk's records or one top-level record)."""
    starts: dict[int, list[int]] = {}
    lens: dict[int, list[int]] = {}
    times: dict[int, list[int]] = {}
    for op, b, e in _records(recs, p, end):
        if op == _CHANNEL:
            cid = struct.unpack_from('<H', recs, b)[0]
            channels[cid] = _str(recs, b + 4)[0]
            if channels[cid] in wanted_topics:
                wanted.add(cid)
        elif op == _MESSAGE:
            cid, _, log_time = struct.unpack_from('<HIQ', recs, b)
            if cid in wanted:
                starts.setdefault(cid, []).append(off + b + _MSG_FIELDS)
                lens.setdefault(cid, []).append(e - b - _MSG_FIELDS)
                times.setdefault(cid, []).append(log_time)
    for cid in starts:
        collected[channels[cid]].append(
            (np.array(starts[cid], np.int64), np.array(lens[cid], np.int64), np.array(times[cid], np.int64)))


# --------------------------------------------------------------------------------------------- salvage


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
        target, staging, crashed = src, src.with_name(src.name + '.salvage'), f.with_name(f.name + '.crashed')
    else:
        target = Path(out) if out is not None else f.with_name(f.stem + '_salvaged')
        staging, crashed = target, None
    per_topic: dict[str, int] = {}
    with BagWriter(staging, custom_data=scan.custom, mcap_name=f.name if crashed else None) as w:
        channel_topic: dict[int, str] = {}
        for cid, (topic, sid, meta) in scan.channels.items():
            if topic in per_topic:
                continue
            name, msgdef = scan.schemas.get(sid, ('', ''))
            qos = parse_qos(meta.get('offered_qos_profiles', ''))
            w.add_topic(topic, name, qos, msgdef=msgdef, rihs01=meta.get('topic_type_hash', ''))
            per_topic[topic] = 0
            channel_topic[cid] = topic
        for cid, log_time, which, b, e in scan.messages:
            topic = channel_topic.get(cid)
            if topic is not None:
                w.write(topic, log_time, scan.bufs[which][b:e])
                per_topic[topic] += 1
    if crashed is not None:
        f.replace(crashed)
        (src / 'metadata.yaml').unlink(missing_ok=True)
        for item in staging.iterdir():
            item.replace(target / item.name)
        staging.rmdir()
    return SalvageResult(sum(per_topic.values()), target, per_topic, tuple(damaged), scan.lost_periods(),
                         crashed)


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
                op, b, e = next(_records(buf, p, len(buf)))
                if op == _CHUNK:
                    self._take_chunk(buf, b, e)
                elif op in (_SCHEMA, _CHANNEL, _MESSAGE, _METADATA):
                    self._take(buf, 0, p, e)
            except _CUT:
                resume = _next_chunk(buf, p + 1)
                damaged.append((p, resume if resume is not None else len(buf)))
                if resume is None:
                    break
                p = resume
                continue
            p = e
            if op in (_DATA_END, _FOOTER):
                break
        return damaged

    def _summary(self, buf: bytes) -> None:
        """Schemas and channels of an intact summary section (a damaged chunk may have held them)."""
        try:
            start = struct.unpack_from('<Q', buf, len(buf) - _FOOTER_LEN + 9)[0]
            if buf[-len(MAGIC):] == MAGIC and 0 < start < len(buf) - _FOOTER_LEN:
                for op, b, e in _records(buf, start, len(buf) - _FOOTER_LEN):
                    if op in (_SCHEMA, _CHANNEL):
                        self._take(buf, 0, b - 9, e)
        except _CUT:
            pass

    def _take_chunk(self, buf: bytes, b: int, e: int) -> None:
        crc = struct.unpack_from('<I', buf, b + 24)[0]
        compression, rb, re_, size = _chunk(buf, b, e)
        recs = _decompress(compression, memoryview(buf)[rb:re_], size)
        if crc and zlib.crc32(recs) != crc:
            raise ValueError('chunk CRC mismatch')
        n_messages = len(self.messages)
        try:
            self._take(recs, len(self.bufs), 0, len(recs))
        except _CUT:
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
        for op, b, e in _records(recs, p, end):
            if op == _SCHEMA:
                sid = struct.unpack_from('<H', recs, b)[0]
                name, q = _str(recs, b + 2)
                _, q = _str(recs, q)
                (n,) = struct.unpack_from('<I', recs, q)
                self.schemas[sid] = (name, recs[q + 4:q + 4 + n].decode('utf-8'))
            elif op == _CHANNEL:
                cid, sid = struct.unpack_from('<HH', recs, b)
                topic, q = _str(recs, b + 4)
                _, q = _str(recs, q)
                self.channels[cid] = (topic, sid, _map(recs, q)[0])
            elif op == _MESSAGE:
                cid, _, log_time = struct.unpack_from('<HIQ', recs, b)
                self.messages.append((cid, log_time, which, b + _MSG_FIELDS, e))
            elif op == _METADATA:
                name, q = _str(recs, b)
                if name == 'rosbag2':
                    meta = yaml.safe_load(_map(recs, q)[0].get('serialized_metadata', '')) or {}
                    self.custom.update({str(k): str(v) for k, v in (meta.get('custom_data') or {}).items()})


_CUT = (EOFError, struct.error, ValueError, UnicodeDecodeError, yaml.YAMLError, StopIteration)


def _next_chunk(buf: bytes, p: int) -> int | None:
    """The offset of the next valid Chunk record at or after ``p`` (its CRC checked), or None."""
    while (q := buf.find(bytes([_CHUNK]), p)) >= 0:
        p = q + 1
        try:
            _, b, e = next(_records(buf, q, len(buf)))
            crc = struct.unpack_from('<I', buf, b + 24)[0]
            compression, rb, re_, size = _chunk(buf, b, e)
            if not crc or zlib.crc32(_decompress(compression, memoryview(buf)[rb:re_], size)) == crc:
                return q
        except _CUT:
            continue
    return None
