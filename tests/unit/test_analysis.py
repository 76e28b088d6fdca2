"""analysis: fast CDR decoding vs rosbags, a hand-made run with a known answer, figures from raw messages."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from runbags import TS, joint_state, odometry, write_run

from dr_ugv_analysis import (
    analyze,
    analyze_bags,
    compare,
    cross_track,
    decode_topic,
    format_table,
    report_json,
    write_csv,
)
from dr_ugv_analysis.plots import plot_runs
from dr_ugv_bag import BagWriter, MissingTopicError, open_bag, read_raw

L_PATH = np.array([[0.0, 0.0], [8.0, 0.0], [8.0, 8.0]])

STATE = 'dr_ugv_msgs/msg/ControllerState'

def test_decoder_matches_rosbags(tmp_path: Path) -> None:
    """Template (vectorised) and one-by-one decoding give rosbags' values, also for mixed layouts."""
    bag = tmp_path / 'b'
    rng = np.random.default_rng(0)
    js_type, ts_type = 'sensor_msgs/msg/JointState', 'sensor_msgs/msg/TimeReference'
    with BagWriter(bag) as w:
        w.add_topic('/odom', 'nav_msgs/msg/Odometry')
        w.add_topic('/js', js_type)
        w.add_topic('/tr', ts_type)
        w.add_topic('/state', STATE)
        for k in range(300):
            t = 5.0 + 0.1 * k
            frame = 'odom' if k % 7 else 'map_long_name'
            o = odometry(t, *rng.normal(size=2), rng.normal(), 0.3)
            o.header.frame_id = frame
            w.write('/odom', k, TS.serialize_cdr(o, 'nav_msgs/msg/Odometry'))
            names = ['left_wheel_joint', 'right_wheel_joint'][::1 if k % 5 else -1]
            effort = rng.normal(size=2) if k % 3 else ()
            js = joint_state(t, names, rng.normal(size=2), rng.normal(size=2), effort)
            w.write('/js', k, TS.serialize_cdr(js, js_type))
            source = 'sample' if k % 4 else 'none'
            tr = TS.types[ts_type](header=o.header, time_ref=o.header.stamp, source=source)
            w.write('/tr', k, TS.serialize_cdr(tr, ts_type))
            r, y, u = rng.normal(size=3)
            state = TS.types[STATE](header=o.header, reference=r, measurement=y if k % 3 else math.nan,
                                    command=u, running=bool(k % 2), output_used=y, model_output=math.nan,
                                    error=r - y, slow_output=u / 2)
            w.write('/state', k, TS.serialize_cdr(state, STATE))
    raw = read_raw(open_bag(bag), ['/odom', '/js', '/tr', '/state'])
    for vectorize in (True, False):
        odom, lab = decode_topic(raw['/odom'], 'nav_msgs/msg/Odometry',
                                 ['sec', 'nanosec', 'x', 'y', 'qz', 'qw', 'vx'], vectorize=vectorize)
        js, js_lab = decode_topic(raw['/js'], js_type, ['sec', 'velocity[0]', 'velocity[1]', 'effort[1]'],
                                  vectorize=vectorize)
        tr, tr_lab = decode_topic(raw['/tr'], ts_type, ['nanosec', 'ref_sec'], vectorize=vectorize)
        fields = [f for f, _ in TS.fielddefs[STATE][1]][1:]        # the stack's own: numbers after a header
        st, _ = decode_topic(raw['/state'], STATE, ['sec', *fields], vectorize=vectorize)
        for i in range(300):
            o = TS.deserialize_cdr(bytes(raw['/odom'].message(i)), 'nav_msgs/msg/Odometry')
            p = o.pose.pose
            assert (odom['sec'][i], odom['nanosec'][i]) == (o.header.stamp.sec, o.header.stamp.nanosec)
            assert [odom[k][i] for k in ('x', 'y', 'qz', 'qw', 'vx')] == [
                p.position.x, p.position.y, p.orientation.z, p.orientation.w, o.twist.twist.linear.x]
            assert lab[i]['frame_id'] == o.header.frame_id
            j = TS.deserialize_cdr(bytes(raw['/js'].message(i)), js_type)
            assert js_lab[i]['name'] == tuple(j.name)
            assert [js['velocity[0]'][i], js['velocity[1]'][i]] == list(j.velocity)
            assert js['effort[1]'][i] == j.effort[1] if len(j.effort) else math.isnan(js['effort[1]'][i])
            r = TS.deserialize_cdr(bytes(raw['/tr'].message(i)), ts_type)
            assert (tr_lab[i]['source'], tr['nanosec'][i], tr['ref_sec'][i]) == (
                r.source, r.header.stamp.nanosec, r.time_ref.sec)
            s = TS.deserialize_cdr(bytes(raw['/state'].message(i)), STATE)
            np.testing.assert_equal([st[f][i] for f in ['sec', *fields]],
                                    [s.header.stamp.sec, *(float(getattr(s, f)) for f in fields)])


def test_cross_track_l_path() -> None:
    xy = np.array([[2.0, 0.3], [9.0, 4.0], [10.0, -1.0], [-1.0, 0.0], [7.8, 0.5]])
    dist, head = cross_track(xy, np.zeros(5), L_PATH)
    np.testing.assert_allclose(dist, [0.3, 1.0, math.hypot(2, 1), 1.0, 0.2])
    np.testing.assert_allclose(head, [0, -np.pi / 2, 0, 0, -np.pi / 2])


def test_heading_error_on_a_leg_driven_twice_uses_the_segment_driven() -> None:
    there_and_back = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 0.0]])
    xy = np.array([[0.5, 0.01], [1.5, -0.02], [1.0, 0.03]])
    yaw = np.array([0.02, np.pi - 0.01, -np.pi + 0.05])     # out, back, back
    dist, head = cross_track(xy, yaw, there_and_back)
    np.testing.assert_allclose(dist, [0.01, 0.02, 0.03], atol=1e-12)
    np.testing.assert_allclose(head, [0.02, -0.01, 0.05], atol=1e-12)


def test_hand_made_run_known_answer(tmp_path: Path) -> None:
    """Straight path, 0.1 m offset, 0.05 rad heading error, 0.5 A; 7 V (saturated) for 2 s, then 2 V."""
    bag = tmp_path / 'straight'
    write_run(bag, np.array([[0.0, 0.0], [20.0, 0.0]]), duration_s=10.0, T=0.1, N=5, speed=0.5,
              offset=lambda t: 0.1, heading_offset=0.05, goal_at_s=8.0,
              voltage=lambda t: 7.0 if t < 2 - 1e-9 else 2.0, current=lambda t: 0.5)
    r = analyze(bag).report
    assert r.goal_reached and r.completion_time_s == pytest.approx(8.0)
    assert r.pose_samples == 81 and r.sensor_samples == 17
    for v in (r.xte_rms_m, r.xte_mean_abs_m, r.xte_p95_m, r.xte_max_m):
        assert v == pytest.approx(0.1, abs=1e-12)
    assert r.heading_rms_rad == pytest.approx(0.05) and r.heading_max_rad == pytest.approx(0.05)
    per_wheel = 19 * 7 * 0.5 * 0.1 + 61 * 2 * 0.5 * 0.1   # V_k i_k held over the period ending at t_k
    assert r.motor_energy_left_J == pytest.approx(per_wheel)
    assert r.motor_energy_J == pytest.approx(2 * per_wheel)
    assert r.sensor_energy_J == pytest.approx(0.17)
    assert r.total_energy_J == pytest.approx(2 * per_wheel + 0.17)
    assert r.saturation_time_left_s == pytest.approx(2.0) and r.dead_zone_time_right_s == 0.0
    assert (r.strategy, r.N, r.scenario) == ('MBDR', 5, 'synthetic')


def test_figures_against_raw_messages(tmp_path: Path) -> None:
    """Every figure recomputed here with rosbags deserialize and plain Python loops."""
    bag = tmp_path / 'l_run'
    write_run(bag, L_PATH, duration_s=40.0, N=4, offset=lambda t: 0.2 * np.sin(0.4 * t) + 0.03,
              heading_offset=-0.04, goal_at_s=30.0)
    r = analyze(bag).report
    topics: dict[str, list] = {}
    with AnyReader([bag]) as rd:
        for c, t, d in rd.messages():
            topics.setdefault(c.topic, []).append((t, rd.deserialize(d, c.msgtype)))

    def sec(h) -> float:
        return h.stamp.sec + h.stamp.nanosec * 1e-9

    t0 = sec(topics['/odom'][0][1].header)
    goal_log = min(t for t, m in topics['/pursuit/tracking'] if m.goal_reached)
    t_end = max(sec(m.header) for t, m in topics['/odom'] if t <= goal_log) - t0
    path = [(p.pose.position.x, p.pose.position.y) for p in topics['/path'][-1][1].poses]
    errs, heads = [], []
    for _, m in topics['/odom']:
        if sec(m.header) - t0 > t_end + 1e-9:
            continue
        px, py = m.pose.pose.position.x, m.pose.pose.position.y
        q = m.pose.pose.orientation
        yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y ** 2 + q.z ** 2))
        best = None
        for (ax, ay), (bx, by) in zip(path[:-1], path[1:], strict=True):
            dx, dy = bx - ax, by - ay
            u = min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)))
            dist = math.hypot(px - ax - u * dx, py - ay - u * dy)
            if best is None or dist < best[0]:
                best = (dist, math.atan2(dy, dx))
        errs.append(best[0])
        heads.append(abs(math.remainder(yaw - best[1], 2 * math.pi)))
    errs, heads = np.array(errs), np.array(heads)
    assert r.completion_time_s == pytest.approx(t_end)
    assert r.pose_samples == len(errs)
    assert r.xte_rms_m == pytest.approx(math.sqrt(np.mean(errs ** 2)))
    assert r.xte_mean_abs_m == pytest.approx(np.mean(errs))
    assert r.xte_max_m == pytest.approx(errs.max())
    assert r.xte_p95_m == pytest.approx(np.percentile(errs, 95))
    assert r.heading_rms_rad == pytest.approx(math.sqrt(np.mean(heads ** 2)))
    assert r.heading_max_rad == pytest.approx(heads.max())

    energy = 0.0
    cur = {sec(m.header): m.effort for _, m in topics['/wheel_currents']}
    prev = None
    for _, m in topics['/joint_states']:
        t = sec(m.header) - t0
        if t > t_end + 1e-9:
            continue
        p = sum(v * i for v, i in zip(m.effort, cur[sec(m.header)], strict=True))
        if prev is not None:
            energy += p * (t - prev[0])
        prev = (t, p)
    assert r.motor_energy_J == pytest.approx(energy)

    refs = [(sec(m.header) - t0, list(m.velocity)) for _, m in topics['/wheel_speed_ref']]
    sq = [[], []]
    for _, m in topics['/joint_states']:
        t = sec(m.header) - t0
        held = [v for tr, v in refs if tr <= t + 1e-9]
        if held and t <= t_end + 1e-9:
            for w in range(2):
                sq[w].append(held[-1][w] - m.velocity[w])
    assert r.wheel_speed_rms_left_rad_s == pytest.approx(math.sqrt(np.mean(np.square(sq[0]))))
    assert r.wheel_speed_max_right_rad_s == pytest.approx(np.max(np.abs(sq[1])))

    samples = sum(1 for _, m in topics['/sensor/schedule']
                  if m.source == 'sample' and sec(m.header) - t0 <= t_end + 1e-9)
    energies = [m.energy for t, m in topics['/sensor/energy'] if t <= goal_log]
    assert r.sensor_samples == samples and r.sensor_energy_J == pytest.approx(energies[-1])


def test_missing_topic_and_other_bags_still_reported(tmp_path: Path) -> None:
    good = tmp_path / 'good'
    write_run(good, L_PATH, duration_s=5.0)
    no_odom = tmp_path / 'no_odom'
    write_run(no_odom, L_PATH, duration_s=5.0, skip=['/odom'])
    runs, errors = analyze_bags([no_odom, good, tmp_path / 'absent'])
    assert [Path(run.report.bag).name for run in runs] == ['good']
    assert len(errors) == 2
    assert isinstance(errors[0], MissingTopicError)
    for e, name in zip(errors, ['no_odom', 'absent'], strict=True):
        assert '\n' not in str(e) and name in str(e)
    assert '/odom' in str(errors[0])


def test_no_energy_topic_uses_custom_data(tmp_path: Path) -> None:
    bag = tmp_path / 'noenergy'
    write_run(bag, L_PATH, duration_s=5.0, N=5, skip=['/sensor/energy'],
              custom_data={'sensor_energy_per_sample_J': '0.5'})
    r = analyze(bag).report
    assert r.sensor_samples == 11 and r.sensor_energy_J == pytest.approx(5.5) and not r.goal_reached


def test_missing_path(tmp_path: Path) -> None:
    bag = tmp_path / 'nopath'
    write_run(bag, L_PATH, duration_s=2.0, skip=['/path'])
    with pytest.raises(MissingTopicError, match='/path'):
        analyze(bag)


def test_compare_table_json_csv_plots(tmp_path: Path) -> None:
    a, b = tmp_path / 'a', tmp_path / 'b'
    write_run(a, L_PATH, duration_s=20.0, goal_at_s=15.0)
    write_run(b, L_PATH, duration_s=20.0, goal_at_s=15.0, N=10, offset=lambda t: 0.1 * np.sin(0.3 * t),
              custom_data={'strategy': 'IC'})
    runs = [analyze(a), analyze(b)]
    reports = [run.report for run in runs]
    rel = compare(reports)
    assert rel[0]['xte_rms_m'] == 0.0
    x0, x1 = reports[0].xte_rms_m, reports[1].xte_rms_m
    assert rel[1]['xte_rms_m'] == pytest.approx((x1 - x0) / x0)
    assert rel[1]['sensor_samples'] == pytest.approx(-0.5, abs=0.05)
    table = format_table(reports)
    assert 'a (base)' in table and '%)' in table and 'xte_rms_m' in table
    doc = json.loads(json.dumps(report_json(reports)))
    keys = {'bag', 'strategy', 'N', 'goal_reached', 'completion_time_s', 'xte_rms_m', 'xte_mean_abs_m',
            'xte_p95_m', 'xte_max_m', 'heading_rms_rad', 'sensor_samples', 'sensor_energy_J',
            'motor_energy_J', 'total_energy_J'}
    assert keys <= doc['runs'][0].keys() and doc['runs'][1]['strategy'] == 'IC' and doc['runs'][1]['N'] == 10
    write_csv(reports, tmp_path / 'r.csv')
    rows = list(csv.DictReader((tmp_path / 'r.csv').open()))
    assert len(rows) == 2 and float(rows[1]['xte_rms_m']) == pytest.approx(reports[1].xte_rms_m)
    for png in plot_runs(runs, tmp_path / 'plots'):
        assert png.stat().st_size > 10_000


def test_dead_zone_and_saturation_times_are_whole_periods_the_same_whatever_the_runs_length(tmp_path):
    """Counted periods times T, T taken from the stamps in integer ns: bit for bit n * T, and equal for a
    run that goes on a few periods longer (a float time axis made T differ in its last digits, and a loaded
    machine's run differed from a quiet one's)."""
    volts = lambda t: 0.2 if t % 2.0 < 0.5 else (7.0 if t % 2.0 < 0.8 else 3.0)     # noqa: E731
    reports = []
    for seconds in (12.0, 12.3):
        bag = tmp_path / f'run_{seconds}'
        write_run(bag, np.array([[0.0, 0.0], [20.0, 0.0]]), duration_s=seconds, voltage=volts,
                  custom_data={'dead_zone_V': '0.5', 'saturation_V': '6'})
        reports.append(analyze(bag, allow_incomplete=True).report)
    T = round(0.1 * 1e9) * 1e-9
    for r in reports:
        for value in (r.dead_zone_time_left_s, r.saturation_time_left_s):
            n = round(value / T)
            assert n > 0 and value == n * T
