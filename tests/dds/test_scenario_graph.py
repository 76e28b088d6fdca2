"""The scenario through the real node graph (separate processes over DDS), against the offline run.

A small H (0.3 m legs) keeps each run to a few seconds of wall time.
"""
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from dr_ugv_analysis import analyze
from dr_ugv_bag import open_bag
from dr_ugv_bag.comparison import compare_bags
from dr_ugv_bag.types import typestore
from dr_ugv_experiments.cli import main
from dr_ugv_experiments.offline import run_offline
from dr_ugv_experiments.runner import RunError, run_scenario, scenario_overrides
from dr_ugv_experiments.scenario import ScenarioError

from conftest import small_h as make_small_h

PER_PERIOD = ['/clock', '/odom', '/joint_states', '/wheel_currents', '/wheel_encoders', '/sensor/schedule',
              '/sensor/energy', '/left/voltage_cmd', '/right/voltage_cmd', '/left/controller_state',
              '/right/controller_state']


@pytest.fixture(scope='module')
def small_h(tmp_path_factory):
    return make_small_h(tmp_path_factory.mktemp('scenario'), model='plant', duration_limit=200.0,
                        name='small_h')


def commands(bag):
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        out = {}
        wanted = [c for c in reader.connections if c.topic.endswith('voltage_cmd')]
        for conn, _, raw in reader.messages(wanted):
            msg = reader.deserialize(raw, conn.msgtype)
            k = round((msg.header.stamp.sec * 1e9 + msg.header.stamp.nanosec) / 1e8)
            out[(conn.topic, k)] = msg.voltage
        return out


@pytest.mark.parametrize('strategy, unmodelled', [('fast', {}), ('ic', {}), ('mbdr', {}),
                                                   ('ic', {'lag': 0.03, 'delay': 2})])
def test_the_graph_drives_the_h_to_its_end_exactly_as_the_offline_run(small_h, strategy, unmodelled,
                                                                      tmp_path):
    # the last: the servos with an extra pole and a transport delay, which the simulator node's parameters
    # and the wheel controllers' discrete plant carry
    scn = small_h(strategy=strategy, N=1 if strategy == 'fast' else 3,
                  actuator={'saturation': 11.1, 'dead_zone': 0.5, **unmodelled})
    result = run_scenario(scn, tmp_path / 'bag')
    offline = run_offline(scn)
    assert result.goal_reached and offline.goal_reached
    report = analyze(tmp_path / 'bag').report
    assert report.goal_reached and report.xte_max_m < 0.05
    assert report.completion_time_s == pytest.approx(offline.t[-1], abs=1e-6)
    cmd = commands(tmp_path / 'bag')
    for j, wheel in enumerate(('left', 'right')):
        ros = np.array([cmd[(f'/{wheel}/voltage_cmd', k)] for k in range(len(offline.t))])
        np.testing.assert_allclose(ros, offline.command[:, j], atol=1e-9)


def test_every_period_is_recorded_once_and_a_rerun_reproduces_every_message(small_h, tmp_path):
    scn = small_h(strategy='ic-realign', N=3, disturbance={'amplitude': 0.3, 'omega': 0.2},
                  sensor={'kind': 'random', 'p_loss': 0.2})
    first = run_scenario(scn, tmp_path / 'a')
    bag = open_bag(tmp_path / 'a')
    periods = bag.topics['/clock'].message_count
    assert periods >= first.periods
    for topic in PER_PERIOD:                     # nothing lost, nothing twice
        assert bag.topics[topic].message_count == periods, topic
    samples = bag.topics['/sensor/pose'].message_count
    assert bag.topics['/sensor/wheel_speeds'].message_count == samples
    assert bag.topics['/wheel_speed_ref'].message_count == samples
    assert samples < periods / 3                 # every third period, minus the random losses
    assert bag.topics['/path'].message_count == 1
    # `dr-ugv scenario replay` re-runs the scenario stored in the bag for as many periods, and compares.
    assert main(['scenario', 'replay', str(tmp_path / 'a'), '--out', str(tmp_path / 'b')]) == 0
    assert open_bag(tmp_path / 'b').custom_data['scenario_yaml'] == bag.custom_data['scenario_yaml']
    assert compare_bags(tmp_path / 'a', tmp_path / 'b') == []


@pytest.mark.parametrize('hosted', [False, True], ids=['processes', 'hosted'])
def test_a_node_that_fails_stops_the_run_with_its_message(small_h, tmp_path, hosted):
    scn = small_h(strategy='mbdr')
    scn.path_file.rename(scn.path_file.with_suffix('.gone'))     # the planner cannot read its path
    try:
        with pytest.raises(RunError, match="pure_pursuit exited with 2: .*parameter 'path_file'"):
            run_scenario(scn, tmp_path / 'bag', hosted=hosted)
    finally:
        scn.path_file.with_suffix('.gone').rename(scn.path_file)


def test_a_discrete_controller_is_refused_by_the_runner_naming_the_key(small_h, tmp_path):
    # the scenario validator accepts a discrete G_R^T; the node's parameters take a PID only
    scn = small_h(controller={'num': [6.0, -1.0], 'den': [1.0, -1.0], 'dt': 0.1})
    with pytest.raises(ScenarioError) as err:
        scenario_overrides(scn)
    assert (err.value.key, err.value.message) == ('controller', 'the wheel controller node takes a PID '
                                                               '({kind: pid, Kp, Ti, Td, Nd})')


def test_the_recorded_feedback_decodes_into_numbers_and_tf_is_the_odometry(small_h, tmp_path):
    """What a viewer plots: stamped feedback with numeric fields, decoded by rosbags with the stack's types
    registered from the bag's own schemas (its default store is Jazzy's alone); /tf with the pose of /odom."""
    run_scenario(small_h(strategy='mbdr', N=3), tmp_path / 'bag')
    with AnyReader([tmp_path / 'bag'], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        msgs = {}
        for conn, _, raw in reader.messages():
            msgs.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    # mcap's ROS 2 decoder (Foxglove's) reads them from the bag's schemas too, field for field
    with open(next((tmp_path / 'bag').glob('*.mcap')), 'rb') as fh:
        foxglove = {}
        for _, channel, _, m in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            foxglove.setdefault(channel.topic, []).append(m)
    for topic in ('/left/controller_state', '/pursuit/tracking', '/sensor/energy', '/right/voltage_cmd'):
        fields = [name for name, _ in typestore().fielddefs[msgs[topic][0].__msgtype__][1]][1:]  # no header
        np.testing.assert_equal([[getattr(m, f) for f in fields] for m in foxglove[topic]],
                                [[getattr(m, f) for f in fields] for m in msgs[topic]])
    stamps, tables = {}, {}
    for topic, numeric in (('/pursuit/tracking', ('cross_track_error', 'heading_error', 'progress',
                                                  'linear_velocity')),
                           ('/sensor/energy', ('samples', 'lost', 'energy')),
                           ('/left/controller_state', ('reference', 'command', 'slow_output')),
                           ('/right/voltage_cmd', ('voltage',))):
        tables[topic] = table = np.array([[getattr(m, key) for key in numeric] for m in msgs[topic]], float)
        assert np.isfinite(table).all() and len(table) == len(msgs[topic]), topic
        stamps[topic] = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs[topic]]
        assert stamps[topic] == sorted(stamps[topic]) and len(set(stamps[topic])) == len(stamps[topic])
    assert np.all(np.diff(tables['/sensor/energy'][:, 2]) >= 0)       # the sensor's energy only grows
    odom, tf = msgs['/odom'], msgs['/tf']
    assert len(tf) == len(odom)
    for o, t in zip(odom, tf, strict=True):
        (tr,) = t.transforms
        assert (tr.header.stamp, tr.header.frame_id) == (o.header.stamp, 'odom')
        assert tr.child_frame_id == 'base_link'
        p = o.pose.pose
        assert (tr.transform.translation.x, tr.transform.translation.y, tr.transform.rotation.z,
                tr.transform.rotation.w) == (p.position.x, p.position.y, p.orientation.z, p.orientation.w)
    assert o.pose.covariance[0] == o.pose.covariance[35] == 1e-9 and o.pose.covariance[1] == 0.0


def test_a_real_time_run_ends_at_its_duration_limit_counted_from_the_simulators_first_period(small_h,
                                                                                             tmp_path):
    # at wall-clock pace the simulator starts without waiting for the others: the recorder's first complete
    # period can come after the simulator's first, and the limit must not be counted from there
    result = run_scenario(small_h(duration_limit=1.5), tmp_path / 'bag', realtime=True)
    assert (result.outcome, result.periods) == ('duration_limit', 15)
    assert result.wall_time >= 1.5                  # at the wall clock's pace
    report = analyze(tmp_path / 'bag').report
    assert report.complete and report.duration_s == pytest.approx(1.5, abs=1e-9)
    assert report.outcome == 'duration_limit'


def test_a_hosted_run_records_the_very_messages_of_a_run_with_a_process_per_node(small_h, tmp_path):
    scn = small_h(strategy='mbdr', N=3, disturbance={'amplitude': 0.3, 'omega': 0.2},
                  sensor={'kind': 'random', 'p_loss': 0.2})
    # both stopped by the simulator itself at one period (a stop at the goal comes when the runner sees it)
    hosted = run_scenario(scn, tmp_path / 'hosted', duration=40.0, hosted=True)
    processes = run_scenario(scn, tmp_path / 'processes', duration=40.0)
    outcomes = {(r.outcome, r.periods) for r in (hosted, processes)}
    assert outcomes == {('duration_limit', 400)}
    assert compare_bags(tmp_path / 'processes', tmp_path / 'hosted') == []
    assert analyze(tmp_path / 'hosted').report.complete
