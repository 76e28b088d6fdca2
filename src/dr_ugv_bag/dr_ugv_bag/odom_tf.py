"""/tf from /odom, in CDR: the transform ``odom`` → ``base_link`` that a full install's simulator publishes,
made by the recorder where tf2_msgs has no wheel (so a bag opened in Foxglove or RViz has its frames).

nav_msgs/Odometry begins with the fields of a geometry_msgs/TransformStamped (header, child_frame_id,
then the pose: a position and an orientation, as a translation and a rotation); a TFMessage holds a
sequence of them, whose 4-byte count shifts the alignment, so the bytes are rewritten, not copied. No ROS
import; rosbags' serializer is the test's reference.
"""
from __future__ import annotations

import struct

from dr_ugv_bag.stamps import cdr_string

__all__ = ['TF_TYPE', 'tf_from_odometry']

TF_TYPE = 'tf2_msgs/msg/TFMessage'


def tf_from_odometry(odom: bytes | memoryview) -> bytes:
    """The CDR TFMessage of one transform, header.frame_id → child_frame_id, at the odometry's pose and
    stamp (ValueError or struct.error on a malformed message)."""
    sec, nanosec = struct.unpack_from('<iI', odom, 4)
    p, frame = cdr_string(odom, 12)
    p, child = cdr_string(odom, p)
    p += -(p - 4) % 8
    pose = struct.unpack_from('<7d', odom, p)
    out = bytearray(bytes(odom[:4]))
    out += struct.pack('<IiI', 1, sec, nanosec)
    for text in (frame, child):
        out += b'\0' * (-(len(out) - 4) % 4)
        raw = text.encode('utf-8') + b'\0'
        out += struct.pack('<I', len(raw)) + raw
    out += b'\0' * (-(len(out) - 4) % 8)
    out += struct.pack('<7d', *pose)
    return bytes(out)
