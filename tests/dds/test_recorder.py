"""The recorder node over real DDS: no loss, clean close on SIGINT/SIGTERM, salvage after SIGKILL."""
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from rosproc import ros_env, start

from dr_ugv_bag import salvage

TOPICS = ['/chatter:std_msgs/msg/String', '/js:sensor_msgs/msg/JointState', '/quiet:std_msgs/msg/String']

PUBLISHER = textwrap.dedent('''
    import sys, time
    import rclpy
    from rclpy.qos import QoSProfile, DurabilityPolicy, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    count, rate = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('test_publisher')
    durable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    chatter = node.create_publisher(String, '/chatter', durable)
    volatile = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    js = node.create_publisher(JointState, '/js', volatile)
    start = time.time()
    while min(chatter.get_subscription_count(), js.get_subscription_count()) == 0:
        if time.time() - start > 20:
            sys.exit('no subscriber')
        time.sleep(0.05)
    time.sleep(0.5)          # let the recorder match back
    start = time.time()
    for i in range(count):
        chatter.publish(String(data=str(i)))
        js.publish(JointState(name=['w'], velocity=[float(i)]))
        while time.time() - start < (i + 1) / rate:
            time.sleep(0.0002)
    print('published', flush=True)
    time.sleep(float(sys.argv[3]))
''')


def record(tmp_path, count, rate, linger=1.0):
    env = ros_env()
    bag = tmp_path / 'bag'
    rec = start('dr_ugv_bag', 'recorder', env, '-p', f'output:={bag}', '-p', f'topics:={TOPICS}',
                '-p', "custom_data:=['strategy=ic', 'N=3']")
    pub = subprocess.run([sys.executable, '-c', PUBLISHER, str(count), str(rate), str(linger)], env=env,
                         capture_output=True, text=True, timeout=120)
    assert pub.returncode == 0, pub.stderr
    return rec, bag


def read(bag):
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        data = {}
        for conn, _, raw in reader.messages():
            data.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
        return data, {c.topic: c for c in reader.connections}, reader


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_every_message_is_recorded_and_the_bag_closes_on_a_signal(tmp_path, sig):
    rec, bag = record(tmp_path, 600, 1000.0)
    rec.send_signal(sig)
    _, err = rec.communicate(timeout=30)
    assert rec.returncode == 0, err
    data, conns, reader = read(bag)
    assert [int(m.data) for m in data['/chatter']] == list(range(600))
    assert [m.velocity[0] for m in data['/js']] == [float(i) for i in range(600)]
    assert '/quiet' in conns and '/quiet' not in data                       # declared, no messages
    assert conns['/chatter'].ext.offered_qos_profiles[0].durability.name == 'TRANSIENT_LOCAL'
    assert conns['/js'].ext.offered_qos_profiles[0].durability.name == 'VOLATILE'
    meta = (bag / 'metadata.yaml').read_text()
    assert 'version: 9' in meta and "strategy: ic" in meta and 'storage_identifier: mcap' in meta


def test_bad_parameters_stop_the_recorder_with_a_message_naming_them(tmp_path):
    env = ros_env()
    proc = start('dr_ugv_bag', 'recorder', env, '-p', f'output:={tmp_path / "b"}',
                 '-p', "topics:=['/x:no_pkg/msg/Nothing']")
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert "parameter 'topics': 'no_pkg/msg/Nothing' is not in a message package" in err


def test_salvage_after_sigkill_recovers_the_complete_chunks(tmp_path):
    rec, bag = record(tmp_path, 400, 400.0, linger=2.5)     # > the recorder's 1 s flush period
    time.sleep(0.5)
    rec.send_signal(signal.SIGKILL)
    rec.communicate(timeout=30)
    assert not (bag / 'metadata.yaml').exists()
    result = salvage(bag)
    data, _, _ = read(bag)
    assert result.messages_saved == len(data['/chatter']) + len(data['/js']) == 800
    assert [int(m.data) for m in data['/chatter']] == list(range(400))


@pytest.mark.parametrize('log_time, clock_readers', [('stamp', 1), ('receive', 2)])
def test_a_recorder_that_logs_stamps_follows_no_clock(tmp_path, log_time, clock_readers):
    """With sim time, rclpy subscribes a node to /clock to move its clock: a lockstep recorder logs each
    message at its stamp and reads no clock, so /clock reaches it once (to be recorded), not twice."""
    from dr_ugv_experiments.graph import Probe, domain_id
    rec = start('dr_ugv_bag', 'recorder', ros_env(), '-p', f'output:={tmp_path / "bag"}', '-p',
                "topics:=['/clock:rosgraph_msgs/msg/Clock']", '-p', f'log_time:={log_time}',
                '-p', 'use_sim_time:=true')
    try:
        with Probe(domain=domain_id()) as probe:
            def readers():
                return [i for i in probe.node.get_subscriptions_info_by_topic('/clock')
                        if i.node_name == 'recorder']
            probe.wait_for(lambda: len(readers()) >= clock_readers, 20, what='the recorder on /clock')
            time.sleep(1.0)                   # nothing more comes
            assert len(readers()) == clock_readers
    finally:
        rec.send_signal(signal.SIGINT)
        rec.communicate(timeout=30)
    assert rec.returncode == 0
