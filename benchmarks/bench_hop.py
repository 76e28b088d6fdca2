"""The cost of one message hop between two rclpy processes: the floor under the lockstep graph's speed.

A pinger publishes a sensor_msgs/JointState on /ping with the lockstep QoS; an echo process (the same
LeanExecutor the nodes spin) publishes it back on /pong; the next ping goes out when the pong is in.
Reported: the round-trip wall time (two hops) and the CPU each process spends per round trip (its
main thread and Fast DDS's threads: take, conversion to Python, publish, delivery).

Run: .venv/bin/python benchmarks/bench_hop.py [--rounds 20000] [--json]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import rclpy
from bench_lockstep import cpu_seconds, percentile
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from dr_ugv_experiments.domains import claim_domain
from dr_ugv_experiments.graph import die_with_parent
from dr_ugv_ros.node import LeanExecutor, StopSignal
from dr_ugv_ros.qos import STREAM_QOS


def echo(domain: int) -> None:
    rclpy.init(domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('hop_echo')
    pub = node.create_publisher(JointState, '/pong', STREAM_QOS)
    node.create_subscription(JointState, '/ping', pub.publish, STREAM_QOS)
    try:
        LeanExecutor(node, StopSignal()).spin()
    except rclpy.executors.ExternalShutdownException:
        pass


def ping(rounds: int) -> dict:
    domain = claim_domain().id     # held until this process exits
    env = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    peer = subprocess.Popen([sys.executable, __file__, '--echo', str(domain)], env=env,
                            preexec_fn=die_with_parent)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    rclpy.init(domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('hop_ping')
    pub = node.create_publisher(JointState, '/ping', STREAM_QOS)
    trips: list[float] = []
    sent = [0.0]

    def send() -> None:
        sent[0] = time.perf_counter()
        pub.publish(JointState(name=['left_wheel_joint'], effort=[1.0]))

    def on_pong(_msg: JointState) -> None:
        trips.append(time.perf_counter() - sent[0])
        if len(trips) < rounds:
            send()
        else:
            rclpy.try_shutdown()
    node.create_subscription(JointState, '/pong', on_pong, STREAM_QOS)
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() < 1 or node.count_publishers('/pong') < 1:
        if time.monotonic() > deadline:
            raise TimeoutError('the echo process did not match')
        time.sleep(0.05)
    time.sleep(0.5)
    cpu0 = (cpu_seconds(peer.pid), cpu_seconds(os.getpid()))
    send()
    try:
        LeanExecutor(node).spin()
    except rclpy.executors.ExternalShutdownException:
        pass
    cpu = (cpu_seconds(peer.pid) - cpu0[0], cpu_seconds(os.getpid()) - cpu0[1])
    peer.terminate()
    peer.wait(10)
    return {'rounds': len(trips), 'round_trip_ms': {q: percentile(trips, p) * 1e3
                                                     for q, p in (('p10', .1), ('p50', .5), ('p90', .9))},
            'cpu_us_per_round_trip': {'echo': cpu[0] / len(trips) * 1e6, 'pinger': cpu[1] / len(trips) * 1e6}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--rounds', type=int, default=20000)
    parser.add_argument('--json', action='store_true', help='print the result as JSON')
    parser.add_argument('--echo', type=int, metavar='DOMAIN', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo is not None:
        echo(args.echo)
        return
    r = ping(args.rounds)
    if args.json:
        print(json.dumps(r, indent=2))
        return
    rt, cpu = r['round_trip_ms'], r['cpu_us_per_round_trip']
    print(f"{r['rounds']} round trips of a JointState between two rclpy processes (two hops each)")
    print(f"  round trip  p10 {rt['p10']:.3f} ms, p50 {rt['p50']:.3f} ms, p90 {rt['p90']:.3f} ms")
    print(f"  cpu         echo {cpu['echo']:.0f} µs, pinger {cpu['pinger']:.0f} µs per round trip")


if __name__ == '__main__':
    main()
