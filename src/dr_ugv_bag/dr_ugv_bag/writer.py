"""Writing a bag: :class:`BagWriter` (see the package's docstring for the writer choice and the crash
behaviour)."""
from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType

import yaml
from mcap.writer import CompressionType, Writer
from rosbags.interfaces import Qos

from dr_ugv_bag.metadata import TopicInfo, metadata_dict, qos_yaml
from dr_ugv_bag.records import MSG_HEAD
from dr_ugv_bag.types import typestore

__all__ = ['BagWriter', 'DEFAULT_CHUNK_SIZE', 'DEFAULT_CHUNK_DURATION_NS']

DEFAULT_CHUNK_SIZE = 64 * 1024
DEFAULT_CHUNK_DURATION_NS = 1_000_000_000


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
        self._writer.start(profile='ros2', library='dr_ugv_bag')
        self._writer.add_metadata('rosbag2', {'serialized_metadata': self._serialized_metadata()})
        self._typestore = typestore()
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
        info = metadata_dict([(self.mcap_path.name, 0, 0, 0)], [], self.custom_data)
        return yaml.safe_dump(info['rosbag2_bagfile_information'], sort_keys=False)

    def add_topic(
        self, name: str, msgtype: str, qos: Sequence[Qos] = (), *, msgdef: str | None = None,
        rihs01: str | None = None,
    ) -> None:
        """Declare a topic with its type (``pkg/msg/Type``) and offered QoS profiles.

        The message definition and RIHS01 hash come from the type store (Jazzy's and the stack's own types,
        :mod:`dr_ugv_bag.types`) unless given.
        Declaring the same topic again with the same type is a no-op.
        """
        if name in self._topics:
            if self._topics[name].msgtype != msgtype:
                raise ValueError(f'{name}: already declared as {self._topics[name].msgtype}, not {msgtype}')
            return
        if msgdef is None or rihs01 is None:
            if msgtype not in self._typestore.types:
                raise ValueError(f'{name}: type {msgtype} is neither Jazzy\'s nor dr_ugv_msgs\'; '
                                 'give msgdef, rihs01')
            msgdef = self._typestore.generate_msgdef(msgtype, ros_version=2)[0]
            rihs01 = self._typestore.hash_rihs01(msgtype)
        if msgtype not in self._schemas:
            encoding = 'ros2idl' if msgdef.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
            self._schemas[msgtype] = self._writer.register_schema(msgtype, encoding, msgdef.encode())
        self._channels[name] = self._writer.register_channel(
            name, 'cdr', self._schemas[msgtype],
            {'offered_qos_profiles': qos_yaml(qos), 'topic_type_hash': rihs01},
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
        self._chunk_bytes += len(data) + MSG_HEAD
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
        meta = metadata_dict(files, self.topics, self.custom_data)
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
