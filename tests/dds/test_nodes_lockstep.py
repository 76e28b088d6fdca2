"""Lockstep determinism: two runs of one scenario give identical messages on every topic, and every fast
period is published exactly once, in order, by every node that owns it. How a lockstep graph runs: its
processes under SCHED_BATCH, pinned to CPUs, with writers that do not wait for positive ACKs, and /clock
followed only by the node that reads a clock."""
import os
import subprocess
import sys
import textwrap
import time

import pytest

from dr_ugv_bag.rosio import topic_types
from dr_ugv_bringup.stack import stack
from dr_ugv_experiments.domains import claim_domain
from dr_ugv_experiments.graph import Graph, Probe
from dr_ugv_ros.interfaces import ACTIONS, BY_NAME, publishers
from dr_ugv_ros.qos import PROFILES

K = 150
PER_PERIOD = ['/odom', '/joint_states', '/wheel_currents', '/wheel_encoders', '/sensor/schedule',
              '/left/voltage_cmd', '/right/voltage_cmd', '/left/controller_state', '/right/controller_state']


def wait_until_quiet(probe: Probe, topics: list[str], quiet: float = 0.5, timeout: float = 10.0) -> None:
    """Until no topic has received anything for ``quiet`` s."""
    deadline, last, since = time.monotonic() + timeout, None, time.monotonic()
    while time.monotonic() < deadline:
        count = sum(len(probe.get(t)) for t in topics)
        if count != last:
            last, since = count, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return
        time.sleep(0.05)
    raise TimeoutError(f'messages still arriving after {timeout} s')


def run() -> dict[str, list[str]]:
    topics = [t for t in topic_types() if t != '/clock']
    overrides = {'diff_drive_sim': {'duration': K * 0.1, 'wait_for_subscribers': 2,
                                    'disturbance.amplitude': 2.0},
                 # the paper's mismatch (sec. 7.2): model 0.2/(0.2 s + 1)
                 'left_wheel_controller': {'model.num': [0.2], 'model.den': [0.2, 1.0]},
                 'right_wheel_controller': {'model.num': [0.2], 'model.den': [0.2, 1.0]}}
    with claim_domain() as claim, Probe(topics, domain=claim.id, announce=False) as probe, \
            Graph(stack('mbdr', overrides=overrides), domain=claim) as graph:
        graph.start(probe)
        scheduling = {name: os.sched_getscheduler(graph.pid(name)) for name in graph.names}
        cpus = {name: os.sched_getaffinity(graph.pid(name)) for name in graph.names}
        probe.wait_periods(PER_PERIOD, K, 60, graph)
        clock_readers = {i.node_name for i in probe.node.get_subscriptions_info_by_topic('/clock')}
        offers = {t: {(i.node_name, i.topic_type, i.qos_profile.reliability, i.qos_profile.durability)
                      for i in probe.node.get_publishers_info_by_topic(t)} for t in topic_types()}
        graph_topics = {name for name, _ in probe.node.get_topic_names_and_types()}
        wait_until_quiet(probe, topics)   # the last period's messages come on several topics, in any order
        for topic in PER_PERIOD:
            periods = sorted(probe.by_period(topic))          # raises on a period published twice
            assert periods == list(range(len(periods))), topic
        results = graph.stop()
        assert {n: r.returncode for n, r in results.items()} == dict.fromkeys(results, 0)
        # repr: every field, floats exactly (shortest round-trip repr), NaN equal to NaN; not the CDR
        # bytes, whose alignment padding is not initialised
        out = {t: [repr(m) for m in probe.get(t)] for t in topics}
    # several nodes publish /diagnostics and /publish_counts: their interleaving is DDS's, each one's
    # sequence is ours
    out['/diagnostics'].sort()
    out['/publish_counts'].sort()
    assert scheduling == dict.fromkeys(scheduling, os.SCHED_BATCH)
    if len(os.sched_getaffinity(0)) > 1:   # each node on one CPU; a hand-off goes to another CPU
        assert all(len(c) == 1 for c in cpus.values()), cpus
        for a, b in [('diff_drive_sim', 'sensor_gate'), ('sensor_gate', 'pure_pursuit'),
                     ('left_wheel_controller', 'right_wheel_controller')]:
            assert cpus[a] != cpus[b], (a, b, cpus)
    # the simulator is the clock, the gate and the controllers read none: only the planner follows /clock
    assert clock_readers == {'pure_pursuit'}
    # every node publishes what the interface table says, with the type and QoS it says, and nothing else
    nodes = set(cpus)
    actions = {t for a in ACTIONS for t in a.topics}
    # and rcl's own: parameter events, the log, a managed node's lifecycle transition events
    lifecycle = {f'/{n}/transition_event' for n in nodes}
    assert graph_topics - set(BY_NAME) - actions - lifecycle <= {'/parameter_events', '/rosout'}
    for t, offered in offers.items():
        qos = PROFILES[BY_NAME[t].qos]
        assert offered == {(n, BY_NAME[t].type, qos.reliability, qos.durability)
                           for n in publishers(t, nodes)}, t
    return out


def test_two_runs_give_identical_messages():
    first, second = run(), run()
    for topic in first:
        assert first[topic] == second[topic], topic
    assert len(first['/sensor/pose']) == K // 3 + 1 and len(first['/odom']) == K + 1
    assert first['/pursuit/tracking'] and first['/diagnostics']


READER_PROFILE = '''<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <data_reader profile_name="r" is_default_profile="true">
    <qos><disablePositiveAcks><enabled>true</enabled></disablePositiveAcks></qos>
  </data_reader>
</profiles></dds>
'''

ROSOUT_READER = textwrap.dedent('''
    import sys, time
    import rclpy
    from rcl_interfaces.msg import Log
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    rclpy.init()
    node = rclpy.create_node('positive_acks_off_reader')
    names = set()
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(Log, '/rosout', lambda m: names.add(m.name), qos)
    deadline = time.monotonic() + 10
    while sys.argv[1] not in names and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(sys.argv[1] in names)
''')


@pytest.mark.parametrize('lockstep', [True, False])
def test_a_lockstep_graphs_writers_do_not_wait_for_positive_acks(tmp_path, lockstep):
    """Observed from outside: a reader with positive ACKs disabled matches only writers that have them
    disabled too, so it gets the gate's start-up log from /rosout only in a lockstep graph."""
    profile = tmp_path / 'reader.xml'
    profile.write_text(READER_PROFILE)
    with Graph(stack(nodes=('sensor_gate',)), use_sim_time=lockstep) as graph:
        graph.start()
        env = {**graph.env(), 'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile)}
        out = subprocess.run([sys.executable, '-c', ROSOUT_READER, 'sensor_gate'], env=env,
                             capture_output=True, text=True, timeout=60)
        assert graph.stop()['sensor_gate'].returncode == 0
    assert out.stdout.split()[-1] == str(lockstep), out.stderr
