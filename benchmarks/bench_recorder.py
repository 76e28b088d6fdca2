"""The recorder's sustained rate without loss, against what the fastest lockstep run offers it.

A publisher process offers messages at a fixed total rate for a few seconds, with each topic's own QoS
(dr_ugv_bag.rosio.topic_types); the recorder runs as its own process, as in a scenario run, and the
bag is counted afterwards. The rate is raised step by step; the figure is the highest rate at which the
bag holds every message. Then one scenario run with the recorder out of the lockstep loop (the fastest
the graph goes) gives the rate a run offers: messages recorded per wall second of its lockstep; the margin
is the ratio of the two.

Run: .venv/bin/python benchmarks/bench_recorder.py [--seconds 3]
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from dr_ugv_bag import open_bag
from dr_ugv_bag.rosio import recorded_topics
from dr_ugv_base.share import executable
from dr_ugv_bringup.stack import DEFAULT_SCENARIO
from dr_ugv_experiments.runner import run_scenario
from dr_ugv_experiments.scenario import load_scenario

RATES = [1000, 2000, 4000, 8000, 16000, 32000, 64000]

PUBLISHER = textwrap.dedent('''
    import sys, time
    import rclpy
    from dr_ugv_bag.rosio import topic_types
    topics, rate, seconds = sys.argv[1].split(','), float(sys.argv[2]), float(sys.argv[3])
    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    table = topic_types()
    pubs = [(node.create_publisher(table[t][0], t, table[t][1]), table[t][0]()) for t in topics]
    start = time.time()
    while min(p.get_subscription_count() for p, _ in pubs) == 0:
        if time.time() - start > 20:
            sys.exit('no recorder')
        time.sleep(0.05)
    time.sleep(1.0)
    n = int(rate * seconds)
    start = time.perf_counter()
    for i in range(n):
        pub, msg = pubs[i % len(pubs)]
        pub.publish(msg)
        while time.perf_counter() - start < (i + 1) / rate:
            pass
    print(n, time.perf_counter() - start, flush=True)
    time.sleep(2.0)
''')


def trial(topics: list[str], rate: float, seconds: float) -> tuple[int, int, float]:
    """(published, recorded, the rate achieved) at ``rate`` messages/s in all: the publisher, a Python
    process too, may not reach the rate asked for."""
    env = {**os.environ, 'ROS_DOMAIN_ID': str(1 + os.getpid() % 100),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    all_topics, durable = recorded_topics()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'bag'
        exe = executable('dr_ugv_bag', 'recorder')
        wanted = [t for t in all_topics if t.split(':')[0] in topics]
        rec = subprocess.Popen([str(exe), '--ros-args', '-p', f'output:={bag}', '-p', f'topics:={wanted}',
                                '-p', f'durable_topics:={[t for t in durable if t in topics] or [""]}'],
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        pub = subprocess.run([sys.executable, '-c', PUBLISHER, ','.join(topics), str(rate), str(seconds)],
                             env=env, capture_output=True, text=True, timeout=120)
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=60)
        published, took = pub.stdout.split()[:2]
        return int(published), open_bag(bag).message_count, int(published) / float(took)


def offered_rate(duration: float) -> tuple[float, float]:
    """(messages per wall s, lockstep speed) of a scenario run without the recorder in the loop."""
    scn = load_scenario(DEFAULT_SCENARIO)
    with tempfile.TemporaryDirectory() as tmp:
        result = run_scenario(scn, Path(tmp) / 'bag', duration=duration, recorder_window=0)
        messages = open_bag(Path(tmp) / 'bag').message_count
    return messages / (result.sim_time / result.speed), result.speed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=3.0)
    parser.add_argument('--duration', type=float, default=120.0, help='simulated s of the scenario run')
    args = parser.parse_args()
    all_topics = [t.split(':')[0] for t in recorded_topics()[0]]
    sustained = 0
    for label, topics in (('one topic (/odom)', ['/odom']), (f'all {len(all_topics)} topics', all_topics)):
        best = 0
        for rate in RATES:
            published, recorded, achieved = trial(topics, rate, args.seconds)
            lost = published - recorded
            print(f'{label:>18}: {rate:6d} msg/s asked, {achieved:6.0f} achieved, {published} published, '
                  f'{recorded} recorded, {lost} lost')
            if lost:
                break
            best = achieved
        print(f'{label:>18}: sustained without loss up to {best:.0f} msg/s')
        sustained = best
        time.sleep(1.0)
    offered, speed = offered_rate(args.duration)
    print(f'a lockstep run at {speed:.0f}x real time offers {offered:.0f} msg/s: the recorder sustains '
          f'{sustained / offered:.1f}x that (all topics)')


if __name__ == '__main__':
    main()
