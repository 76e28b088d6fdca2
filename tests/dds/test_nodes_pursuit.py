"""pure_pursuit over DDS: the whole graph follows the H path to its end; NaN and stale poses."""
import math
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock

from dr_ugv_base.share import resolve
from dr_ugv_bringup.stack import DEFAULT_PATH, stack
from dr_ugv_experiments.graph import Graph, Probe
from dr_ugv_pursuit.path import load_path
from dr_ugv_pursuit.pursuit import PurePursuit
from dr_ugv_ros.periods import PeriodClock

T = 0.1
CLOCK = PeriodClock(T)
H_VERTICES = np.array([(0, 0), (0, 1), (0, 0.5), (1, 0.5), (1, 1), (1, 0), (1, 0.5), (0, 0.5), (0, 0)], float)


def distance_to_polyline(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Distance (m) of each point to the nearest segment of the polyline (independent of the core)."""
    a, b = vertices[:-1], vertices[1:]
    ab = b - a
    t = np.clip(np.einsum('pki,ki->pk', points[:, None, :] - a[None], ab) / np.einsum('ki,ki->k', ab, ab),
                0, 1)
    feet = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - feet, axis=2), axis=1)


@pytest.mark.parametrize('strategy', ['fast', 'ic', 'mbdr'])
def test_the_robot_follows_the_h_path_to_its_end(strategy):
    topics = ['/odom', '/wheel_encoders', '/pursuit/tracking', '/left/voltage_cmd', '/wheel_speed_ref']
    overrides = {'diff_drive_sim': {'duration': 600.0, 'wait_for_subscribers': 2}}
    with Probe(topics, announce=False) as probe, Graph(stack(strategy, overrides=overrides)) as graph:
        graph.start(probe)
        probe.wait_for(lambda: any(m.goal_reached for m in probe.get('/pursuit/tracking')), 120, graph,
                       'the goal')
        # and stops there: the references after the goal are zero (they may come in after its feedback)
        probe.wait_for(lambda: list(probe.get('/wheel_speed_ref')[-1].velocity) == [0.0, 0.0], 10, graph,
                       'zero references')
        odom = probe.by_period('/odom')
        cmds = probe.by_period('/left/voltage_cmd')
        refs = probe.by_period('/wheel_speed_ref')
        results = graph.stop()
    assert {n: r.returncode for n, r in results.items()} == dict.fromkeys(results, 0)
    K = max(cmds)
    assert sorted(cmds) == list(range(K + 1))                 # every period computed once, in order
    N = 1 if strategy == 'fast' else 3
    assert sorted(refs) == [k for k in range(max(refs) + 1) if k % N == 0]   # the planner runs on samples
    xy = np.array([(odom[k].pose.pose.position.x, odom[k].pose.pose.position.y) for k in sorted(odom)])
    # the path end (= its start) is reached, the robot never left a 5 cm band around the H, and it went
    # round all of it: every vertex (reversal tips, corners) within 6 cm
    assert np.hypot(*xy[-1]) < 0.05
    assert distance_to_polyline(xy, H_VERTICES).max() < 0.05
    gaps = np.min(np.linalg.norm(xy[:, None, :] - H_VERTICES[None], axis=2), axis=0)
    assert gaps.max() < 0.06, gaps


def test_nan_and_stale_poses():
    """pure_pursuit alone; the probe plays /clock and the sensor. A good pose is answered with the core's
    references; a NaN pose with the last references again; a pose 2 s older than the clock with zero."""
    path = load_path(resolve(DEFAULT_PATH))
    with Probe(['/wheel_speed_ref', '/diagnostics', '/pursuit/tracking'], announce=False) as probe, \
            Graph(stack(nodes=('pure_pursuit',), probe=None)) as graph:
        graph.start(probe)
        pose_pub, clock_pub = probe.publisher('/sensor/pose'), probe.publisher('/clock')
        probe.wait_for(lambda: min(pose_pub.get_subscription_count(), clock_pub.get_subscription_count()) > 0,
                       30, graph, 'the planner')

        def send(k: int, x: float, y: float, yaw: float, clock_k: int) -> None:
            clock_pub.publish(Clock(clock=CLOCK.stamp(clock_k)))
            n = len(probe.get('/wheel_speed_ref'))
            time.sleep(0.3)      # let the planner's clock take it
            pose = PoseStamped()
            pose.header.stamp, pose.header.frame_id = CLOCK.stamp(k), 'odom'
            pose.pose.position.x, pose.pose.position.y = x, y
            pose.pose.orientation.z, pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            pose_pub.publish(pose)
            probe.wait_for(lambda: len(probe.get('/wheel_speed_ref')) > n, 10, graph, f'reference {k}')

        send(0, 0.0, 0.0, math.pi / 2, 0)
        send(3, 0.01, 0.05, math.pi / 2 + 0.1, 3)
        send(6, math.nan, 0.1, math.pi / 2, 6)
        send(9, 0.0, 0.1, math.pi / 2, 29)          # sampled at 0.9 s, clock at 2.9 s: 2 s old
        send(30, 0.0, 0.1, math.pi / 2, 30)         # a new diagnostics second: the counters go out
        refs = probe.by_period('/wheel_speed_ref')
        probe.wait_for(lambda: len(probe.get('/diagnostics')) >= 2, 10, graph, 'diagnostics')
        graph.stop()
    core = PurePursuit(path)
    expected = [core.update(0.0, 0.0, math.pi / 2), core.update(0.01, 0.05, math.pi / 2 + 0.1)]
    # within 1e-12: yaw passes through a quaternion
    for k, cmd in zip((0, 3), expected, strict=True):
        assert refs[k].velocity == pytest.approx([cmd.wheel_left, cmd.wheel_right], abs=1e-12)
    assert list(refs[6].velocity) == list(refs[3].velocity)   # NaN: the last references again
    assert list(refs[9].velocity) == [0.0, 0.0]               # stale: stop
    counts = {kv.key: kv.value for kv in probe.get('/diagnostics')[-1].status[0].values}
    assert counts['rejected_nonfinite'] == '1' and counts['stale'] == '1'
