"""diff_drive_sim and sensor_gate over DDS: eq. 12 with dead zone and saturation, the command timeout, the
gate's schedule, energy and input hygiene, start-up errors and clean shutdown."""
import math
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import Header

from dr_ugv_bringup.stack import CONFIG, NodeSpec, stack
from dr_ugv_control.patterns import MeasurementPattern
from dr_ugv_experiments.graph import Graph, Probe, domain_id
from dr_ugv_msgs.msg import WheelCommand
from dr_ugv_ros.periods import PeriodClock

T = 0.1
CLOCK = PeriodClock(T)
K_EQ12, TAU_EQ12 = 0.1276, 0.1235
JOINTS = ['left_wheel_joint', 'right_wheel_joint']


def drive(probe: Probe, voltages) -> None:
    """The probe plays both controllers in lockstep: on the state of period k, the commands of period k."""
    pubs = {w: probe.publisher(f'/{w}/voltage_cmd') for w in ('left', 'right')}

    def on_state(msg: JointState) -> None:
        k = CLOCK.index(msg.header.stamp)
        for w, u in zip(('left', 'right'), voltages(k), strict=True):
            pubs[w].publish(WheelCommand(header=Header(stamp=msg.header.stamp, frame_id=f'{w}_wheel_joint'),
                                         voltage=float(u)))
    probe.subscribe('/wheel_encoders', on_state)


def diagnostics(probe: Probe, node: str) -> dict[str, str]:
    last = [s for m in probe.get('/diagnostics') for s in m.status if s.name.endswith(node)][-1]
    return {kv.key: kv.value for kv in last.values}


def test_wheel_speed_follows_a_voltage_step_as_eq12_with_dead_zone_and_saturation():
    K = 30
    # left: 0.3 V (inside the 0.5 V dead zone) for 10 periods, then 6 V; right: 20 V, clipped to 11.1 V
    volts = lambda k: (0.3 if k < 10 else 6.0, 20.0)  # noqa: E731
    topics = ['/joint_states', '/odom', '/wheel_encoders', '/diagnostics']
    sim = {'duration': K * T, 'wait_for_subscribers': 1}
    with Probe(topics, announce=False) as probe, \
            Graph(stack(nodes=('diff_drive_sim',), overrides={'diff_drive_sim': sim})) as graph:
        drive(probe, volts)
        graph.start(probe)
        probe.wait_periods(['/joint_states', '/odom'], K + 1, 30, graph)
        probe.wait_for(lambda: 'left.time_dead_zone_s' in diagnostics(probe, 'diff_drive_sim') and
                       float(diagnostics(probe, 'diff_drive_sim')['periods']) > K, 10, graph, 'diagnostics')
        joints, odom = probe.by_period('/joint_states'), probe.by_period('/odom')
        diag = diagnostics(probe, 'diff_drive_sim')
        assert graph.stop()['diff_drive_sim'].returncode == 0
    assert sorted(joints) == list(range(K + 1))
    # Independent reference: the exact solution of T dw/dt = K v - w over a period with v held,
    # w(k+1) = a w(k) + K (1 - a) v_eff, a = exp(-T/tau); v_eff = clip(u, 11.1) minus the 0.5 V dead zone.
    a = math.exp(-T / TAU_EQ12)
    w = np.zeros((K + 1, 2))
    for k in range(K):
        u = np.clip(volts(k), -11.1, 11.1)
        v_eff = np.where(np.abs(u) <= 0.5, 0.0, u - np.sign(u) * 0.5)
        w[k + 1] = a * w[k] + K_EQ12 * (1 - a) * v_eff
    got = np.array([joints[k].velocity for k in range(K + 1)])
    np.testing.assert_allclose(got, w, rtol=0, atol=1e-9)
    assert np.all(got[:11, 0] == 0.0)                                   # dead zone: the wheel does not move
    assert got[-1, 1] == pytest.approx(K_EQ12 * 10.6 * (1 - a ** K), abs=1e-9)   # saturated: 11.1 - 0.5 V
    # effort = the terminal voltage held over the period that ended at t_k (battery-clipped command)
    assert [joints[k].effort[1] for k in range(1, K + 1)] == [11.1] * K
    assert joints[5].effort[0] == 0.3 and joints[20].effort[0] == 6.0
    assert float(diag['left.time_dead_zone_s']) == pytest.approx(10 * T)
    assert float(diag['right.time_saturated_s']) == pytest.approx(K * T)
    # the pose: heading exact from the wheel angles, yaw = yaw0 + r/b (theta_r - theta_l) (REP-103, CCW)
    q = odom[K].pose.pose.orientation
    yaw = 2 * math.atan2(q.z, q.w)
    theta = joints[K].position
    expected = math.pi / 2 + 0.035 / 0.15 * (theta[1] - theta[0])
    assert math.remainder(yaw - expected, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert odom[K].header.frame_id == 'odom' and odom[K].child_frame_id == 'base_link'


@pytest.mark.parametrize('acts_on', ['output', 'measurement'])
def test_output_disturbance(acts_on):
    """d(t) = 2 sin(0.2 t) (paper sec. 7.2) on the wheel speed ('output': the wheel moves with it) or on
    the measurement only; 3 V on both wheels, eq. 12 with the 0.5 V dead zone as the undisturbed reference."""
    K = 20
    sim = {'duration': K * T, 'disturbance.amplitude': 2.0, 'disturbance.omega': 0.2,
           'disturbance.acts_on': acts_on, 'wait_for_subscribers': 0}
    with Probe(['/joint_states', '/wheel_encoders'], announce=False) as probe, \
            Graph(stack(nodes=('diff_drive_sim',), overrides={'diff_drive_sim': sim})) as g:
        drive(probe, lambda k: (3.0, 3.0))
        g.start(probe)
        probe.wait_periods(['/joint_states', '/wheel_encoders'], K + 1, 30, g)
        joints, enc = probe.by_period('/joint_states'), probe.by_period('/wheel_encoders')
        g.stop()
    a = math.exp(-T / TAU_EQ12)
    for k in range(K + 1):
        d = 2.0 * math.sin(0.2 * k * T)
        servo = K_EQ12 * 2.5 * (1 - a ** k)
        true = servo + d if acts_on == 'output' else servo
        assert joints[k].velocity[0] == pytest.approx(true, abs=1e-9)
        assert enc[k].velocity[0] == pytest.approx(servo + d, abs=1e-9)


def test_stale_commands_give_zero_volts_in_real_time():
    """lockstep: false, wall clock: one 5 V command, then silence; after command_timeout (0.3 s) the sim
    holds 0 V (diff_drive.held_command)."""
    with Probe(['/joint_states'], announce=False) as probe, Graph(stack(nodes=('diff_drive_sim',), overrides={
            'diff_drive_sim': {'lockstep': False, 'command_timeout': 0.3}}), use_sim_time=False) as graph:
        graph.start(probe)
        # paced by the wall clock: the default policy (SCHED_BATCH is for lockstep graphs only)
        assert os.sched_getscheduler(graph.pid('diff_drive_sim')) == os.SCHED_OTHER
        probe.wait_for(lambda: len(probe.get('/joint_states')) > 5, 30, graph, 'real-time states')
        k_cmd = CLOCK.index(probe.get('/joint_states')[-1].header.stamp)
        for w in ('left', 'right'):
            cmd = WheelCommand(header=Header(stamp=CLOCK.stamp(k_cmd), frame_id=f'{w}_wheel_joint'),
                               voltage=5.0)
            probe.publisher(f'/{w}/voltage_cmd').publish(cmd)
        time.sleep(1.2)
        joints = probe.by_period('/joint_states')
        assert graph.stop()['diff_drive_sim'].returncode == 0
    # effort at t_j is the voltage held over period j-1: 5 V at most while (j-1) - k_cmd <= 3, then 0 V
    held = {j: m.effort[0] for j, m in joints.items() if j > k_cmd}
    assert any(v == 5.0 for v in held.values())
    assert all(v == 0.0 for j, v in held.items() if j - 1 - k_cmd > 3)
    assert all(v in (0.0, 5.0) for v in held.values()) and max(held) - k_cmd > 6


def feed_gate(probe: Probe, states: list[tuple[int, float]], graph: Graph) -> None:
    """The probe plays the simulator: /odom and /wheel_encoders for each (k, value), one period at a time
    (the next once the gate answered the last, as in lockstep)."""
    odom_pub, enc_pub = probe.publisher('/odom'), probe.publisher('/wheel_encoders')
    for k, value in states:
        n = len(probe.get('/sensor/schedule'))
        odom = Odometry(child_frame_id='base_link')
        odom.header.stamp = CLOCK.stamp(k)
        odom.header.frame_id = 'odom'
        odom.pose.pose.position.x, odom.pose.pose.orientation.w = 0.01 * k, 1.0
        odom_pub.publish(odom)
        v = 0.2 if value is None else value
        enc = JointState(name=JOINTS, velocity=[v, -v])
        enc.header.stamp = CLOCK.stamp(k)
        enc_pub.publish(enc)
        if value is not None:
            probe.wait_for(lambda n=n: len(probe.get('/sensor/schedule')) > n, 10, graph, f'period {k}')


GATE_TOPICS = ['/sensor/pose', '/sensor/wheel_speeds', '/sensor/schedule', '/sensor/energy', '/diagnostics']


def test_gate_passes_the_scheduled_samples_stamped_and_counts_their_energy():
    """Closed around the sim with a seeded random pattern: exactly the samples the pattern allows, each
    equal to the state it sampled and stamped with its time; energy = idle + per-sample figures."""
    K, N, p_loss, seed = 60, 2, 0.3, 7
    overrides = {'diff_drive_sim': {'duration': K * T, 'wait_for_subscribers': 2},
                 'sensor_gate': {'pattern.kind': 'random', 'pattern.p_loss': p_loss, 'pattern.seed': seed,
                                 'energy.per_sample': 0.004, 'energy.idle_power': 0.02}}
    with Probe([*GATE_TOPICS, '/odom', '/wheel_encoders'], announce=False) as probe, \
            Graph(stack(N=N, nodes=('diff_drive_sim', 'sensor_gate'), overrides=overrides)) as graph:
        drive(probe, lambda k: (2.0 + 0.1 * k, 4.0))
        graph.start(probe)
        probe.wait_periods(['/sensor/schedule', '/odom', '/wheel_encoders'], K + 1, 30, graph)
        probe.wait_for(lambda: len(probe.get('/sensor/energy')) > K, 10, graph, 'energy')
        sampled = lambda: sum(m.source == 'sample' for m in probe.get('/sensor/schedule'))  # noqa: E731
        probe.wait_for(lambda: len(probe.get('/sensor/pose')) == len(probe.get('/sensor/wheel_speeds'))
                       == sampled(), 10, graph, 'the samples of the schedule')
        sched = probe.by_period('/sensor/schedule')
        pose, speeds = probe.by_period('/sensor/pose'), probe.by_period('/sensor/wheel_speeds')
        odom, enc = probe.by_period('/odom'), probe.by_period('/wheel_encoders')
        energy = probe.get('/sensor/energy')[-1]
        assert {n: r.returncode for n, r in graph.stop().items()} == {'diff_drive_sim': 0, 'sensor_gate': 0}
    pattern = MeasurementPattern(N=N, kind='random', p_loss=p_loss, seed=seed)
    expected = [k for k in range(K + 1) if pattern.available(k)]
    assert 0 < len(expected) < (K + 1) // N + 1               # some scheduled samples were lost
    assert sorted(pose) == sorted(speeds) == expected
    assert [k for k in range(K + 1) if sched[k].source == 'sample'] == expected
    assert all(sched[k].source == 'none' for k in range(K + 1) if k not in expected)
    for k in expected:
        assert pose[k].pose == odom[k].pose.pose and pose[k].header.frame_id == 'odom'
        assert list(speeds[k].velocity) == list(enc[k].velocity)
        assert CLOCK.index(pose[k].header.stamp) == k == CLOCK.index(sched[k].time_ref)
    # energy: idle 0.02 W over t_K - t_0 plus 4 mJ per measurement fired (taken + lost scheduled ones)
    fired = sum(1 for k in range(K + 1) if k % N == 0)
    assert energy.samples == len(expected) and energy.triggered == fired == energy.samples + energy.lost
    assert energy.energy == pytest.approx(0.02 * K * T + 0.004 * fired, rel=1e-12)


def test_gate_rejects_nan_and_out_of_order_states():
    """The probe plays the simulator: a NaN wheel speed at k = 3 (a scheduled sample) is rejected and its
    period is 'none'; an old stamp (k = 2 after k = 7) is rejected as out of order; both counted."""
    with Probe(GATE_TOPICS, announce=False) as probe, \
            Graph(stack(N=3, nodes=('sensor_gate',), probe=None)) as graph:
        graph.start(probe)
        probe.wait_for(lambda: probe.publisher('/odom').get_subscription_count() > 0 and
                       probe.publisher('/wheel_encoders').get_subscription_count() > 0, 30, graph, 'the gate')
        feed_gate(probe, [(k, math.nan if k == 3 else 0.1 * k) for k in range(8)], graph)
        feed_gate(probe, [(2, None)], graph)           # an old stamp again: rejected, no schedule
        feed_gate(probe, [(k, 0.1 * k) for k in range(8, 11)], graph)
        probe.wait_periods(['/sensor/schedule'], 11, 10, graph)
        probe.wait_for(lambda: len(probe.get('/sensor/wheel_speeds')) >= 3, 10, graph, 'the samples')
        probe.wait_for(lambda: any(m.header.stamp.sec >= 1 for m in probe.get('/diagnostics')), 10, graph,
                       'diagnostics')
        sched = probe.by_period('/sensor/schedule')
        speeds = probe.by_period('/sensor/wheel_speeds')
        diag = diagnostics(probe, 'sensor_gate')
        graph.stop()
    assert [sched[k].source for k in range(11)] == ['sample' if k in (0, 6, 9) else 'none' for k in range(11)]
    assert sorted(speeds) == [0, 6, 9]
    # one NaN state; the old stamp came on both input topics
    assert diag['rejected_nonfinite'] == '1' and diag['rejected_out_of_order'] == '2'


BAD = [
    ('dr_ugv_control', 'wheel_controller', {'N': 0}, "parameter 'N'"),
    ('dr_ugv_control', 'wheel_controller', {'period': 0.0}, "parameter 'period'"),
    ('dr_ugv_control', 'wheel_controller', {'strategy': 'pid'}, "parameter 'strategy'"),
    ('dr_ugv_control', 'wheel_controller', {'model.num': [-5.0]}, 'unstable'),
    ('dr_ugv_sim', 'diff_drive_sim', {'left.dead_zone': 20.0}, "parameter 'left.dead_zone'"),
    ('dr_ugv_sim', 'diff_drive_sim', {'right.gain': 200.0}, "parameter 'right.gain'"),
    ('dr_ugv_control', 'wheel_controller', {'period': 11.0}, "parameter 'period'"),
    ('dr_ugv_sim', 'sensor_gate', {'pattern.p_loss': 0.9995}, "parameter 'pattern.p_loss'"),
    ('dr_ugv_sim', 'sensor_gate', {'pattern.kind': 'often'}, "parameter 'pattern.kind'"),
    ('dr_ugv_pursuit', 'pure_pursuit', {'path_file': '/nonexistent.yaml'}, "parameter 'path_file'"),
    ('dr_ugv_pursuit', 'pure_pursuit', {'rotate_exit_angle': 2.0}, 'rotate_exit_angle'),
]


def test_a_wrong_parameter_stops_the_node_with_one_message_naming_it(tmp_path):
    procs = []
    for i, (pkg, exe, overrides, needle) in enumerate(BAD):
        spec = NodeSpec(pkg, exe, f'bad_{i}', [CONFIG + 'common.yaml'], overrides)
        (tmp_path / str(i)).mkdir()
        cmd = spec.command(True, spec.write_overrides(tmp_path / str(i)))
        env = Graph([]).env()
        procs.append((subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                                       stderr=subprocess.PIPE, text=True), needle))
    for proc, needle in procs:
        out, err = proc.communicate(timeout=60)
        fatal = [line for line in (out + err).splitlines() if 'FATAL' in line]
        assert proc.returncode == 2, (needle, out, err)
        assert len(fatal) == 1 and needle in fatal[0], (needle, fatal)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_every_node_exits_cleanly_on_sigint_and_sigterm(sig):
    with Probe(['/sensor/schedule'], announce=False) as probe, Graph(stack('ic')) as graph:
        graph.start(probe)
        probe.wait_for(lambda: len(probe.get('/sensor/schedule')) > 20, 60, graph, 'a running graph')
        results = graph.stop(sig)
    assert {n: r.returncode for n, r in results.items()} == dict.fromkeys(results, 0), \
        {n: r.stderr[-500:] for n, r in results.items()}
    assert domain_id() == graph.domain


def test_in_lockstep_the_simulator_waits_for_the_recorder_within_its_window():
    """With recorder_window W the simulator publishes period k only once /recorder/progress has reached
    k - W: here the probe plays the controllers and a recorder that holds nothing, then periods up to 6."""
    W = 4
    sim = {'duration': 5.0, 'wait_for_subscribers': 1, 'recorder_window': W}
    with Probe(['/odom'], announce=False) as probe, \
            Graph(stack(nodes=('diff_drive_sim',), overrides={'diff_drive_sim': sim})) as graph:
        drive(probe, lambda k: (1.0, 1.0))
        progress = probe.publisher('/recorder/progress')
        graph.start(probe)
        probe.wait_periods(['/odom'], W, 30, graph)             # periods 0 … W - 1 need nothing held
        time.sleep(1.0)                                          # at lockstep speed: dozens of periods
        assert sorted(probe.by_period('/odom')) == list(range(W))
        progress.publish(TimeReference(header=Header(stamp=CLOCK.stamp(6)), time_ref=CLOCK.stamp(6)))
        probe.wait_periods(['/odom'], 6 + W + 1, 30, graph)
        time.sleep(1.0)
        assert sorted(probe.by_period('/odom')) == list(range(6 + W + 1))
