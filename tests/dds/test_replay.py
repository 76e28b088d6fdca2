"""`dr-ugv bag replay` over real DDS: a recorder sees exactly the recorded bytes again."""
import signal
import subprocess
import time

import numpy as np
from rosproc import ROOT, ros_env, start
from runbags import TOPICS, TS, M, stamp, write_run

from dr_ugv_bag import BagWriter, open_bag, read_raw

DR_UGV = ROOT / '.venv' / 'bin' / 'dr-ugv'


def padded(cdr: bytes) -> bytes:
    return cdr + bytes(-len(cdr) % 4)


def test_replay_publishes_every_recorded_message_unchanged(tmp_path):
    original, copy = tmp_path / 'run', tmp_path / 'replayed'
    write_run(original, np.array([[0.0, 0.0], [5.0, 0.0]]), duration_s=3.0)
    env = ros_env()
    topics = [f'{name}:{msgtype}' for name, (msgtype, _) in TOPICS.items()]
    rec = start('dr_ugv_bag', 'recorder', env, '-p', f'output:={copy}', '-p', f'topics:={topics}')
    time.sleep(1.0)
    out = subprocess.run([str(DR_UGV), 'bag', 'replay', str(original), '--rate', '20', '--wait', '30'],
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    rec.send_signal(signal.SIGINT)
    assert rec.wait(timeout=30) == 0
    a, b = open_bag(original), open_bag(copy)
    assert sorted(a.topics) == sorted(b.topics) and '/tf' in a.topics
    raw_a, raw_b = read_raw(a, sorted(a.topics)), read_raw(b, sorted(a.topics))
    for name in a.topics:
        # DDS carries a payload padded with zeros to a multiple of 4 bytes; nothing else may change.
        sent = [padded(bytes(raw_a[name].message(i))) for i in range(len(raw_a[name]))]
        assert sent == [bytes(raw_b[name].message(i)) for i in range(len(raw_b[name]))], name
    assert f'replayed {a.message_count} messages' in out.stdout and 'skipped' not in out.stderr


def test_replay_skips_a_type_not_installed_and_says_so(tmp_path):
    bag = tmp_path / 'foreign'
    with BagWriter(bag) as w:        # a bag from a robot with a message package this machine lacks
        w.add_topic('/battery', 'robot_msgs/msg/Battery', msgdef='float64 volts\n',
                    rihs01='RIHS01_' + '0' * 64)
        w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        for k in range(3):
            volts = M['std_msgs/msg/Float64'](data=12.0)          # the same layout as the foreign type
            w.write('/battery', k * 10**8, TS.serialize_cdr(volts, 'std_msgs/msg/Float64'))
            w.write('/clock', k * 10**8, TS.serialize_cdr(M['rosgraph_msgs/msg/Clock'](clock=stamp(0.1 * k)),
                                                          'rosgraph_msgs/msg/Clock'))
    out = subprocess.run([str(DR_UGV), 'bag', 'replay', str(bag), '--rate', '20'], env=ros_env(),
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert 'replayed 3 messages' in out.stdout
    assert 'skipped (message type not installed): /battery' in out.stderr


def test_replay_of_a_missing_bag_is_one_line(tmp_path):
    out = subprocess.run([str(DR_UGV), 'bag', 'replay', str(tmp_path / 'none')], env=ros_env(),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and out.stderr.strip().count('\n') == 0 and 'no such file' in out.stderr
