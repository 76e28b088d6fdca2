"""Type hashes (RIHS01) as rosidl computed them at build time and as a running graph announces them."""
from __future__ import annotations

import json
from pathlib import Path

from ament_index_python.packages import get_package_share_directory


def rosidl_hashes(package: str, kind: str, name: str) -> dict[str, str]:
    """The RIHS01 hashes rosidl computed when it built ``package`` (its type description file)."""
    with open(Path(get_package_share_directory(package), kind, f'{name}.json')) as f:
        return {h['type_name']: h['hash_string'] for h in json.load(f)['type_hashes']}


def advertised(node, topic: str) -> set[str]:
    """The type hashes the publishers of ``topic`` announce on the graph (what a Jazzy peer checks)."""
    return {f'RIHS{h.version:02d}_{bytes(h.value).hex()}'
            for h in (i.topic_type_hash for i in node.get_publishers_info_by_topic(topic))}
