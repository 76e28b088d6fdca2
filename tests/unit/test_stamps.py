"""Stamps from raw CDR (dr_ugv_bag.stamps) against rosbags' own serialization, and the recorder's
bookkeeping of complete periods."""
import numpy as np
import pytest
from runbags import M, header, joint_state, stamp, status

from dr_ugv_bag.nodes.recorder import PeriodProgress
from dr_ugv_bag.stamps import has_leading_stamp, stamp_ns, stamps_ns
from dr_ugv_bag.types import typestore

TS = typestore()
T_NS = 1_234_567_891_230          # 1234.567891230 s


def cdr(msg, msgtype: str) -> bytes:
    return bytes(TS.serialize_cdr(msg, msgtype))


TRANSFORM = M['geometry_msgs/msg/Transform'](
    translation=M['geometry_msgs/msg/Vector3'](x=1.0, y=0.0, z=0.0),
    rotation=M['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))
CASES = {
    'sensor_msgs/msg/JointState': lambda t: joint_state(t, ['a', 'b'], [1.0], [2.0], [3.0]),
    'rosgraph_msgs/msg/Clock': lambda t: M['rosgraph_msgs/msg/Clock'](clock=stamp(t)),
    'sensor_msgs/msg/TimeReference': lambda t: M['sensor_msgs/msg/TimeReference'](
        header=header(t, 'frame'), time_ref=stamp(0.0), source='sample'),
    'diagnostic_msgs/msg/DiagnosticStatus': lambda t: status('x', {'a': '1', 'stamp_s': repr(t)}),
    'tf2_msgs/msg/TFMessage': lambda t: M['tf2_msgs/msg/TFMessage'](transforms=[
        M['geometry_msgs/msg/TransformStamped'](header=header(t), child_frame_id='base_link',
                                                transform=TRANSFORM)]),
}


@pytest.mark.parametrize('msgtype', CASES)
def test_the_stamp_of_each_kind_of_message(msgtype):
    data = cdr(CASES[msgtype](T_NS * 1e-9), msgtype)
    assert stamp_ns(msgtype, data) == T_NS


def test_messages_without_a_stamp_have_none():
    for msgtype, msg in (('diagnostic_msgs/msg/DiagnosticStatus', status('x', {'a': '1'})),
                         ('tf2_msgs/msg/TFMessage', M['tf2_msgs/msg/TFMessage'](transforms=[])),
                         ('std_msgs/msg/String', M['std_msgs/msg/String'](data='x'))):
        assert stamp_ns(msgtype, cdr(msg, msgtype)) is None, msgtype
    assert has_leading_stamp('nav_msgs/msg/Odometry') and not has_leading_stamp('std_msgs/msg/String')


@pytest.mark.parametrize('msgtype', ['sensor_msgs/msg/JointState', 'diagnostic_msgs/msg/DiagnosticStatus'])
def test_many_stamps_at_once_equal_one_by_one(msgtype):
    times = [0.1 * k + 5 for k in range(7)]
    blobs = [cdr(CASES[msgtype](t), msgtype) for t in times]
    buf = np.frombuffer(b''.join(blobs), np.uint8)
    lengths = np.array([len(b) for b in blobs])
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    assert list(stamps_ns(buf, starts, lengths, msgtype)) == [stamp_ns(msgtype, b) for b in blobs]


def test_complete_periods_need_every_topic_and_every_period():
    p = PeriodProgress(['/a', '/b'], first=0)
    for k in range(5):
        p.add('/a', k)
    assert p.complete == -1                    # /b has nothing yet
    p.add('/b', 0)
    p.add('/b', 2)                             # 1 missing: 2 waits
    assert p.complete == 0
    p.add('/b', 1)
    assert p.complete == 2
    p.add('/b', 3)
    p.add('/b', 4)
    p.add('/b', 4)                             # a repeat changes nothing
    assert p.complete == 4


def test_without_a_first_period_each_topic_starts_at_its_first_message():
    p = PeriodProgress(['/a', '/b'], first=None)
    p.add('/a', 100)
    assert p.complete == -1
    p.add('/b', 100)
    p.add('/b', 101)
    assert p.complete == 100
