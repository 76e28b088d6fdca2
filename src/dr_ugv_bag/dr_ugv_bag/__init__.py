"""rosbag2 bags on MCAP: write, open, read raw messages fast, salvage after a hard kill.

Modules: :mod:`.errors`, :mod:`.metadata` (rosbag2 v9), :mod:`.records` (MCAP record bytes), :mod:`.writer`,
:mod:`.reader` (open, verify the indexes, read raw), :mod:`.salvage`.

A bag is a folder ``<bag>/`` with ``metadata.yaml`` (rosbag2 version 9, storage ``mcap``) and one
``<bag>/<bag>_0.mcap``. It opens in rosbags' ``AnyReader`` (Jazzy type store) and in mcap's reader
with mcap-ros2-support.

Writer choice: the ``mcap`` package's ``Writer`` plus our own ``metadata.yaml``, not rosbags'
``rosbag2.Writer``. The latter fixes its chunk size at 1 MiB and has no flush, so a kill loses up to a
megabyte (about a minute of this robot's topics). ``mcap.Writer.flush()`` closes the chunk in progress
and hands it to the OS, which lets us bound the chunk both in bytes and in time. We also write
rosbag2's ``rosbag2`` metadata record (custom data, distro) right after the MCAP header, so that
:func:`salvage` recovers the custom data of a bag that never got its ``metadata.yaml``. The same
:func:`.metadata.metadata_dict` function writes the ``metadata.yaml`` of a closed bag and of a salvaged one.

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
from dr_ugv_bag.errors import (
    BagError,
    BagMissingError,
    CorruptBagError,
    IncompleteBagError,
    MissingTopicError,
    NotABagError,
)
from dr_ugv_bag.metadata import Bag, TopicInfo, qos_profile
from dr_ugv_bag.reader import RawMessages, open_bag, read_raw
from dr_ugv_bag.salvage import SalvageResult, salvage
from dr_ugv_bag.writer import BagWriter

__all__ = [
    'BagError', 'BagMissingError', 'NotABagError', 'CorruptBagError', 'MissingTopicError',
    'IncompleteBagError', 'TopicInfo', 'Bag', 'RawMessages', 'BagWriter', 'SalvageResult',
    'qos_profile', 'open_bag', 'read_raw', 'salvage',
]
