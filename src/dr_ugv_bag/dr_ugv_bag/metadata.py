"""rosbag2 v9 metadata: the topic and bag descriptions, QoS profiles by their rosbag2 names, and the
``metadata.yaml`` contents that both the writer and salvage write."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

__all__ = ['ROS_DISTRO', 'TopicInfo', 'Bag', 'qos_profile', 'qos_yaml', 'offered_qos', 'metadata_dict']

ROS_DISTRO = 'jazzy'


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
    """A validated bag: folder, its MCAP files, topics, custom data, time span (ns). ``topics`` is keyed by
    the interface table's names: a bag recorded under a namespace (its custom data ``namespace``) has its
    topics there, each :class:`TopicInfo` with the name it has in the file."""

    path: Path
    files: tuple[Path, ...]
    topics: dict[str, TopicInfo]
    custom_data: dict[str, str]
    message_count: int
    start_ns: int
    duration_ns: int

    @property
    def namespace(self) -> str:
        return self.custom_data.get('namespace', '')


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


def offered_qos(text: str | list) -> tuple[Qos, ...]:
    """A topic's recorded offered QoS (rosbag2's YAML string, or its list); ValueError saying why where the
    record is damaged (rosbags raises whatever the bad text makes it raise)."""
    try:
        return tuple(parse_qos(text or []))
    except (ReaderError, yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ValueError(f'a damaged offered_qos_profiles record ({type(exc).__name__})') from None


def qos_yaml(qos: Sequence[Qos]) -> str:
    """The v9 list form of the QoS profiles as a YAML string (MCAP channel metadata, as rosbag2 writes it)."""
    return yaml.safe_dump(dump_qos_v9(list(qos)), sort_keys=False).strip() if qos else ''


def metadata_dict(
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
