"""The message types of a dr-ugv bag in one rosbags type store: Jazzy's (rosbags' own store) and the stack's
(dr_ugv_msgs, read from its installed definitions, found through the ament index as on a full install).

The writer takes each topic's schema (definition and RIHS01 hash) from it, the stamp reader its layouts.
"""
from __future__ import annotations

import functools
from pathlib import Path

from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg
from rosbags.typesys.store import Typestore

__all__ = ['OWN_PACKAGE', 'typestore']

OWN_PACKAGE = 'dr_ugv_msgs'


@functools.cache
def typestore() -> Typestore:
    """Jazzy's types and dr_ugv_msgs'. RuntimeError when dr_ugv_msgs is not installed."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    store = get_typestore(Stores.ROS2_JAZZY)
    try:
        share = Path(get_package_share_directory(OWN_PACKAGE))
    except PackageNotFoundError:
        raise RuntimeError(f'{OWN_PACKAGE} is not installed (run ./scripts/setup.sh, or colcon build and '
                           'source install/setup.bash)') from None
    types = {}
    for msg in sorted((share / 'msg').glob('*.msg')):
        types.update(get_types_from_msg(msg.read_text(), f'{OWN_PACKAGE}/msg/{msg.stem}'))
    store.register(types)
    return store
