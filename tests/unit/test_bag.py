"""The bag package: bags written here open in rosbags and mcap; raw reads match; salvage after SIGKILL;
bad inputs."""
from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from runbags import TS, odometry, write_run

from dr_ugv_bag import (
    BagError,
    BagMissingError,
    BagWriter,
    CorruptBagError,
    NotABagError,
    open_bag,
    qos_profile,
    read_raw,
    salvage,
)

L_PATH = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 6.0]])


@pytest.fixture(scope='module')
def run_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp('bags') / 'run'
    write_run(bag, L_PATH, duration_s=20.0, goal_at_s=18.0)
    return bag


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_bag_opens_in_anyreader_and_mcap(tmp_path: Path, compression: str) -> None:
    bag = tmp_path / 'b'
    n = write_run(bag, L_PATH, duration_s=5.0, compression=compression)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap' and meta['message_count'] == n
    assert meta['custom_data']['strategy'] == 'MBDR' and meta['relative_file_paths'] == ['b_0.mcap']
    topics = {t['topic_metadata']['name']: t['topic_metadata'] for t in meta['topics_with_message_count']}
    assert topics['/path']['offered_qos_profiles'][0]['durability'] == 'transient_local'
    assert topics['/odom']['offered_qos_profiles'][0]['depth'] == 5
    with AnyReader([bag], default_typestore=TS) as r:
        msgs = [(c.topic, r.deserialize(raw, c.msgtype)) for c, _, raw in r.messages()]
        qos = {c.topic: c.ext.offered_qos_profiles for c in r.connections}
    assert len(msgs) == n
    assert qos['/path'][0].durability == QosDurability.TRANSIENT_LOCAL
    with (bag / 'b_0.mcap').open('rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        decoded = list(reader.iter_decoded_messages())
        assert reader.get_summary().channels[1].metadata['offered_qos_profiles']
    assert len(decoded) == n
    odom = [m for _, ch, _, m in decoded if ch.topic == '/odom']
    assert odom[3].child_frame_id == 'base_link'
    # the stack's own types, from the bag's schemas alone (mcap's ROS 2 decoder, as Foxglove's)
    by_mcap = [(m.samples, m.energy) for _, ch, _, m in decoded if ch.topic == '/sensor/energy']
    assert by_mcap and by_mcap == [(m.samples, m.energy) for topic, m in msgs if topic == '/sensor/energy']


def test_read_raw_matches_anyreader(run_bag: Path) -> None:
    bag = open_bag(run_bag)
    raw = read_raw(bag, ['/odom', '/sensor/energy', '/path'])
    with AnyReader([run_bag]) as r:
        for topic in raw:
            conns = [c for c in r.connections if c.topic == topic]
            ref = [(t, bytes(d)) for _, t, d in r.messages(connections=conns)]
            got = [(int(raw[topic].log_time_ns[i]), bytes(raw[topic].message(i)))
                   for i in range(len(raw[topic]))]
            assert got == ref


def test_writer_flushes_chunks_by_time(tmp_path: Path, monkeypatch) -> None:
    """A bounded chunk duration: about one chunk per second of wall time (here 0.1 s per message), whatever
    the messages' log times."""
    bag = tmp_path / 'b'
    data = TS.serialize_cdr(odometry(0.0, 1.0, 2.0, 0.3), 'nav_msgs/msg/Odometry')
    wall = iter(range(0, 10**12, 100_000_000))
    monkeypatch.setattr('dr_ugv_bag.writer.time.monotonic_ns', lambda: next(wall))
    with BagWriter(bag, chunk_duration_ns=1_000_000_000) as w:
        w.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_profile(5)])
        for k in range(100):
            w.write('/odom', k * 100_000_000, data)
    with (bag / 'b_0.mcap').open('rb') as fh:
        assert len(make_reader(fh).get_summary().chunk_indexes) == 10


CHILD = textwrap.dedent('''
    import sys, time
    from runbags import TS, odometry
    from dr_ugv_bag import BagWriter, qos_profile
    w = BagWriter(sys.argv[1], custom_data={'strategy': 'fast', 'N': '3'}, chunk_duration_ns=50_000_000)
    w.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_profile(5)])
    k = 0
    while True:
        msg = odometry(k * 0.01, float(k), 0.0, 0.0)
        w.write('/odom', k * 10_000_000, TS.serialize_cdr(msg, 'nav_msgs/msg/Odometry'))
        k += 1
        if k % 5 == 0:
            w.flush()
            print(w.message_count, flush=True)
        time.sleep(0.0005)
''')


def test_salvage_after_sigkill(tmp_path: Path) -> None:
    bag = tmp_path / 'killed'
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(__file__).parents[1]),   # runbags
                                                        os.environ.get('PYTHONPATH', '')]))
    proc = subprocess.Popen([sys.executable, '-c', CHILD, str(bag)], stdout=subprocess.PIPE, text=True,
                            env=env)
    flushed = 0
    deadline = time.monotonic() + 60
    while flushed < 200 and time.monotonic() < deadline:
        flushed = int(proc.stdout.readline())
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    proc.stdout.close()
    assert flushed >= 200
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(NotABagError):
        open_bag(bag)
    mcap_file = bag / 'killed_0.mcap'
    complete = []
    with mcap_file.open('rb') as fh:
        try:
            for _, _, msg in NonSeekingReader(fh).iter_messages(log_time_order=False):
                complete.append(msg.log_time)
        except EndOfFile:
            pass
    result = salvage(bag)
    assert result.messages_saved == len(complete) >= flushed
    assert result.crashed_file is not None and result.crashed_file.exists()
    with AnyReader([bag]) as r:
        xs = [r.deserialize(d, c.msgtype).pose.pose.position.x for c, _, d in r.messages()]
        assert r.connections[0].ext.offered_qos_profiles[0].depth == 5
    assert xs == [float(k) for k in range(result.messages_saved)]
    assert open_bag(bag).custom_data == {'strategy': 'fast', 'N': '3'}


def test_salvage_cut_mid_chunk(run_bag: Path, tmp_path: Path) -> None:
    """Cut a bag inside a chunk: every chunk ending before the cut is saved, nothing else."""
    with (run_bag / 'run_0.mcap').open('rb') as fh:
        reader = make_reader(fh)
        chunks = reader.get_summary().chunk_indexes
        log_times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=False)]
    data = (run_bag / 'run_0.mcap').read_bytes()
    cut_chunk = chunks[len(chunks) // 2]
    cut = cut_chunk.chunk_start_offset + cut_chunk.chunk_length // 2
    damaged = tmp_path / 'cut'
    damaged.mkdir()
    (damaged / 'cut_0.mcap').write_bytes(data[:cut])
    with pytest.raises(CorruptBagError):
        read_raw_from(damaged / 'cut_0.mcap')
    expected = 0
    try:
        for _ in NonSeekingReader(io.BytesIO(data[:cut])).iter_messages(log_time_order=False):
            expected += 1
    except EndOfFile:
        pass
    assert sum(1 for t in log_times if t < cut_chunk.message_start_time) <= expected
    assert expected <= sum(1 for t in log_times if t <= cut_chunk.message_start_time) < len(log_times)
    out = tmp_path / 'fixed'
    result = salvage(damaged, out)
    assert result.messages_saved == expected and result.bytes_lost > 0
    with AnyReader([out]) as r:
        assert sum(1 for _ in r.messages()) == expected
        assert {c.topic for c in r.connections} >= {'/odom', '/path'}
    assert open_bag(out).custom_data['scenario'] == 'synthetic'


def read_raw_from(mcap_file: Path) -> None:
    """open_bag on a folder holding a truncated .mcap with a copied metadata.yaml."""
    folder = mcap_file.parent
    meta = {'rosbag2_bagfile_information': {
        'version': 9, 'storage_identifier': 'mcap', 'relative_file_paths': [mcap_file.name],
        'topics_with_message_count': [], 'message_count': 0, 'starting_time': {'nanoseconds_since_epoch': 0},
        'duration': {'nanoseconds': 0}}}
    (folder / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    try:
        open_bag(folder)
    finally:
        (folder / 'metadata.yaml').unlink()


def _one_line(exc: BagError, name: str) -> str:
    text = str(exc)
    assert '\n' not in text and name in text
    return text


def test_bad_inputs(tmp_path: Path, run_bag: Path) -> None:
    with pytest.raises(BagMissingError) as e:
        open_bag(tmp_path / 'nope')
    assert 'no such file' in _one_line(e.value, 'nope')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(NotABagError) as e:
        open_bag(tmp_path / 'empty')
    assert 'no metadata.yaml' in _one_line(e.value, 'empty')
    (tmp_path / 'garbage.bin').write_bytes(os.urandom(1000))
    with pytest.raises(NotABagError) as e:
        open_bag(tmp_path / 'garbage.bin')
    _one_line(e.value, 'garbage.bin')
    bad_meta = tmp_path / 'badmeta'
    bad_meta.mkdir()
    (bad_meta / 'metadata.yaml').write_text('::: not yaml [')
    with pytest.raises(NotABagError) as e:
        open_bag(bad_meta)
    _one_line(e.value, 'metadata.yaml')
    garbage_mcap = tmp_path / 'garbagemcap'
    garbage_mcap.mkdir()
    (garbage_mcap / 'metadata.yaml').write_text((run_bag / 'metadata.yaml').read_text())
    (garbage_mcap / 'run_0.mcap').write_bytes(os.urandom(5000))
    with pytest.raises(CorruptBagError) as e:
        open_bag(garbage_mcap)
    assert 'not an MCAP' in _one_line(e.value, 'run_0.mcap')
    truncated = tmp_path / 'truncated'
    truncated.mkdir()
    (truncated / 'metadata.yaml').write_text((run_bag / 'metadata.yaml').read_text())
    data = (run_bag / 'run_0.mcap').read_bytes()
    (truncated / 'run_0.mcap').write_bytes(data[:len(data) * 2 // 3])
    with pytest.raises(CorruptBagError) as e:
        open_bag(truncated)
    assert 'truncated' in _one_line(e.value, 'run_0.mcap')
    with pytest.raises(BagMissingError):
        salvage(tmp_path / 'nope')
    with pytest.raises(CorruptBagError):
        salvage(tmp_path / 'garbage.bin')
