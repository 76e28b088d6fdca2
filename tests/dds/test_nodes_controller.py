"""wheel_controller over DDS: closed around the real sim, against the core's offline simulator; NaN and stale
samples with the probe playing sensor and planner."""
import math
import time
from dataclasses import replace

import numpy as np
import pytest
from sensor_msgs.msg import JointState, TimeReference

from dr_ugv_bringup.stack import stack
from dr_ugv_control.actuator import Actuator
from dr_ugv_control.controllers import save_controllers
from dr_ugv_control.loopfile import parse_loop
from dr_ugv_control.simulate import simulate
from dr_ugv_control.strategies import make_strategy
from dr_ugv_control.synthesis import design
from dr_ugv_experiments.graph import Graph, Probe
from dr_ugv_msgs.msg import WheelCommand
from dr_ugv_ros.periods import PeriodClock

T = 0.1
CLOCK = PeriodClock(T)
UGV = parse_loop({'T': T, 'N': 3, 'plant': {'num': [0.1276], 'den': [0.1235, 1]},
                  'controller': {'kind': 'pid', 'Kp': 6, 'Ti': 0.12, 'Td': 0}})
LINEAR = {f'{w}.{key}': value for w in ('left', 'right')
          for key, value in (('dead_zone', 0.0), ('saturation', math.inf))}


def answer_references(probe: Probe, r: dict[str, float]) -> None:
    """The probe plays the planner: a reference on every position sample, stamped like it."""
    pub = probe.publisher('/wheel_speed_ref')

    def on_schedule(msg: TimeReference) -> None:
        if msg.source == 'sample':
            ref = JointState(name=['left_wheel_joint', 'right_wheel_joint'], velocity=[r['left'], r['right']])
            ref.header.stamp = msg.header.stamp
            pub.publish(ref)
    probe.subscribe('/sensor/schedule', on_schedule)


def closed_loop(strategies: dict[str, str], N: int, K: int, r: dict[str, float], right: dict | None = None):
    """Run sim + gate + two controllers for K periods; per wheel (command u, wheel speed y) arrays.
    ``right``: more parameters of the right wheel controller."""
    nodes = ('diff_drive_sim', 'sensor_gate', 'left_wheel_controller', 'right_wheel_controller')
    overrides = {'diff_drive_sim': {'duration': K * T, **LINEAR},
                 'left_wheel_controller': {'strategy': strategies['left']},
                 'right_wheel_controller': {'strategy': strategies['right'], **(right or {})}}
    topics = ['/left/voltage_cmd', '/right/voltage_cmd', '/joint_states']
    with Probe(topics, announce=False) as probe, Graph(stack(N=N, overrides=overrides, nodes=nodes)) as graph:
        answer_references(probe, r)
        graph.start(probe)
        probe.wait_periods(['/joint_states'], K + 1, 60, graph)
        probe.wait_periods(['/left/voltage_cmd', '/right/voltage_cmd'], K, 10, graph)
        results = graph.stop()
        assert {name: res.returncode for name, res in results.items()} == dict.fromkeys(results, 0)
        joints = probe.by_period('/joint_states')
        out = {}
        for i, w in enumerate(('left', 'right')):
            cmds = probe.by_period(f'/{w}/voltage_cmd')
            assert sorted(cmds)[:K] == list(range(K)), 'every period computed once, in order'
            out[w] = (np.array([cmds[k].voltage for k in range(K)]),
                      np.array([joints[k].velocity[i] for k in range(K)]))
        return out


def test_ic_and_mbdr_match_the_offline_simulator_and_track_the_step():
    K, r = 60, {'left': 1.0, 'right': 0.8}
    run = closed_loop({'left': 'ic', 'right': 'mbdr'}, N=3, K=K, r=r)
    for wheel, strategy in (('left', 'ic'), ('right', 'mbdr')):
        ref = simulate(design(UGV), strategy, K, r=r[wheel], actuator=Actuator())
        u, y = run[wheel]
        np.testing.assert_allclose(u, ref.u, rtol=0, atol=1e-9)
        np.testing.assert_allclose(y, ref.y, rtol=0, atol=1e-9)
        # and it is a tracking loop: within 2 % of the step after 3 s (no mismatch, no disturbance)
        assert np.all(np.abs(y[30:] - r[wheel]) < 0.02 * r[wheel]), (wheel, y[30:])


def test_fast_pi_matches_the_offline_simulator_synthesised_or_from_a_controllers_file(tmp_path):
    # The left controller synthesises its loop from its parameters; the right one is given the loop's
    # controllers file, as a scenario run does. Both are the offline simulator's loop.
    K, r = 40, {'left': 1.0, 'right': -0.5}
    save_controllers(design(replace(UGV, N=1)).controllers, tmp_path / 'c.yaml')
    run = closed_loop({'left': 'fast', 'right': 'fast'}, N=1, K=K, r=r,
                      right={'controllers_file': str(tmp_path / 'c.yaml'), 'pid.Kp': 60.0})
    for wheel in ('left', 'right'):
        ref = simulate(design(UGV), 'fast', K, r=r[wheel], actuator=Actuator())
        np.testing.assert_allclose(run[wheel][0], ref.u, rtol=0, atol=1e-9)
        np.testing.assert_allclose(run[wheel][1], ref.y, rtol=0, atol=1e-9)
        assert abs(run[wheel][1][-1] - r[wheel]) < 0.01


def counters(probe: Probe, node: str) -> dict[str, str]:
    last = [s for m in probe.get('/diagnostics') for s in m.status if s.name.endswith(node)][-1]
    return {kv.key: kv.value for kv in last.values}


@pytest.mark.parametrize('strategy', ['ic', 'mbdr'])
def test_nan_sample_is_a_lost_sample_and_a_stale_sensor_stops_the_loop(strategy):
    """The probe plays gate and planner in lockstep with the controller: it publishes the inputs of period
    k+1 when the command of period k arrives. Samples every 3rd period, y(k) = 0.05 k; a NaN at k = 6; the
    sensor dies after k = 12 (schedule 'none') and comes back at k = 30."""
    K, nan_k, dead, back = 40, 6, 12, 30
    y = {k: 0.05 * k for k in range(K)}
    y[nan_k] = math.nan
    sampled = {k: k % 3 == 0 and not (dead < k < back) for k in range(K)}
    topics = ['/left/voltage_cmd', '/left/controller_state', '/diagnostics']
    nodes = ('left_wheel_controller',)
    overrides = {'left_wheel_controller': {'strategy': strategy, 'max_sample_age': 1.0}}
    with Probe(topics, announce=False) as probe, \
            Graph(stack(overrides=overrides, nodes=nodes, probe=None)) as graph:
        inputs = ('/sensor/schedule', '/sensor/wheel_speeds', '/wheel_speed_ref')
        pubs = {t: probe.publisher(t) for t in inputs}

        def send(k: int) -> None:
            stamp = CLOCK.stamp(k)
            if sampled[k]:
                speeds = JointState(name=['left_wheel_joint', 'right_wheel_joint'], velocity=[y[k], 0.0])
                speeds.header.stamp = stamp
                pubs['/sensor/wheel_speeds'].publish(speeds)
                ref = JointState(name=['left_wheel_joint', 'right_wheel_joint'], velocity=[1.0, 1.0])
                ref.header.stamp = stamp
                pubs['/wheel_speed_ref'].publish(ref)
            sched = TimeReference(time_ref=stamp, source='sample' if sampled[k] else 'none')
            sched.header.stamp = stamp
            pubs['/sensor/schedule'].publish(sched)

        def on_command(msg: WheelCommand) -> None:
            k = CLOCK.index(msg.header.stamp)
            if k + 1 < K:
                send(k + 1)
        probe.subscribe('/left/voltage_cmd', on_command)
        graph.start(probe)
        probe.wait_for(lambda: pubs['/sensor/schedule'].get_subscription_count() > 0, 30, graph, 'controller')
        send(0)
        probe.wait_periods(['/left/voltage_cmd', '/left/controller_state'], K, 30, graph)
        probe.wait_for(lambda: any(m.header.stamp.sec >= 3 for m in probe.get('/diagnostics')), 10, graph,
                       'diagnostics')
        u = [probe.by_period('/left/voltage_cmd')[k].voltage for k in range(K)]
        states = probe.by_period('/left/controller_state')
        running = [float(states[k].running) for k in range(K)]
        assert all(states[k].command == u[k] and states[k].reference == 1.0 for k in range(K))
        diag = counters(probe, 'left_wheel_controller')
        assert {n: r.returncode for n, r in graph.stop().items()} == {'left_wheel_controller': 0}

    # Reference: the core strategy fed the same inputs, the NaN as a missing sample (None); stopped
    # (0 V, not stepped) while the newest sample is older than 1 s, i.e. from k = dead + 11; reset and
    # restarted at the first slow-grid period with a fresh sample.
    des = design(UGV)
    ctl = make_strategy(strategy, des.controllers)
    expected, expected_running, last = [], [], 0
    for k in range(K):
        yk = y[k] if sampled[k] and math.isfinite(y[k]) else None
        last = k if yk is not None else last
        if (k - last) * T > 1.0 + 1e-12:
            expected.append(0.0)
            expected_running.append(0.0)
            continue
        if k == back:
            ctl = make_strategy(strategy, des.controllers)
        expected.append(ctl.update(1.0, yk))
        expected_running.append(1.0)
    np.testing.assert_allclose(u, expected, rtol=0, atol=1e-12)
    assert running == expected_running
    assert running[dead + 11 - 1] == 1.0 and running[dead + 11] == 0.0 and running[back] == 1.0
    assert diag['rejected_nonfinite'] == '1' and diag['stale'] == '1' and diag['restarts'] == '1'
    assert diag['samples_missing'] == '1'


def test_a_period_waits_for_its_actuator_and_a_later_one_closes_it_unactuated():
    """No subscriber on /left/voltage_cmd: periods 0-2 (fed in real time, each closed by the next) get 0 V,
    the loop not stepped, counted; period 3 is held, not computed, until an actuator subscribes (as a
    lockstep period would be); then it is computed, and its command is a fresh loop's first one: the
    unactuated periods wound nothing up. The actuator has forward_command_controller's QoS
    (rclcpp::SystemDefaultsQoS, forward_command_controller/src/forward_controllers_base.cpp)."""
    from neighbours import ForeignNode
    from rclpy.qos import qos_profile_system_default

    y = {0: 0.0, 3: 0.2}
    topics = ['/left/controller_state', '/diagnostics']
    overrides = {'left_wheel_controller': {'strategy': 'mbdr', 'diagnostics_period': 0.1}}
    with Probe(topics, announce=False) as probe, ForeignNode('forward_controller') as actuator, \
            Graph(stack(overrides=overrides, nodes=('left_wheel_controller',), probe=None)) as graph:
        inputs = ('/sensor/schedule', '/sensor/wheel_speeds', '/wheel_speed_ref')
        pubs = {t: probe.publisher(t) for t in inputs}

        def send(k: int) -> None:
            stamp = CLOCK.stamp(k)
            if k in y:
                for topic, value in (('/sensor/wheel_speeds', y[k]), ('/wheel_speed_ref', 1.0)):
                    msg = JointState(name=['left_wheel_joint'], velocity=[value])
                    msg.header.stamp = stamp
                    pubs[topic].publish(msg)
            sched = TimeReference(time_ref=stamp, source='sample' if k in y else 'none')
            sched.header.stamp = stamp
            pubs['/sensor/schedule'].publish(sched)
        graph.start(probe)
        probe.wait_for(lambda: all(p.get_subscription_count() for p in pubs.values()), 30, graph,
                       'controller')
        for k in range(4):
            send(k)
        probe.wait_periods(['/left/controller_state'], 3, 10, graph)
        time.sleep(1.0)
        held = dict(probe.by_period('/left/controller_state'))
        actuator.listen('/left/voltage_cmd', WheelCommand, qos_profile_system_default)
        probe.wait_periods(['/left/controller_state'], 4, 10, graph)
        probe.wait_for(lambda: any(CLOCK.index(m.header.stamp) == 3 for m in probe.get('/diagnostics')), 10,
                       graph, 'the diagnostics of period 3')
        states = probe.by_period('/left/controller_state')
        diag = counters(probe, 'left_wheel_controller')
        assert {n: r.returncode for n, r in graph.stop().items()} == {'left_wheel_controller': 0}
    assert sorted(held) == [0, 1, 2]                          # period 3 waited for the actuator
    assert all(held[k].command == 0.0 and not held[k].running for k in range(3))
    assert diag['actuator_unmatched'] == '3'
    fresh = make_strategy('mbdr', design(UGV).controllers)
    assert states[3].running and states[3].command == pytest.approx(fresh.update(1.0, y[3]), abs=1e-12)
    assert states[3].command != 0.0
