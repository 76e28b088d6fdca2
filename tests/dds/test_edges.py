"""The stack beside nodes it did not write: a viewer's echo of every topic, two namespaced stacks in one
domain, and the installed executables started as `ros2 run` users pass parameters."""
import dataclasses
import signal
import threading
import time

import pytest
from neighbours import SUBSCRIBERS, ForeignNode
from rosproc import ros_env, start

from dr_ugv_analysis import analyze
from dr_ugv_bag import open_bag
from dr_ugv_bag.rosio import message_class, topic_types
from dr_ugv_base.share import resolve
from dr_ugv_bringup.stack import NODES, params_files, stack
from dr_ugv_experiments.graph import Graph
from dr_ugv_experiments.runner import run_scenario
from dr_ugv_ros.interfaces import BY_NAME, EVERY_NODE

from conftest import small_h

RVIZ, ECHO_BEST_EFFORT = SUBSCRIBERS[0], SUBSCRIBERS[2]


def test_every_topic_a_running_stack_publishes_reaches_volatile_and_best_effort_viewers():
    """rviz's display QoS (reliable, volatile, depth 5) and a best-effort echo, subscribed to every topic
    the graph's nodes publish while they run (a planner with publish_cmd_vel; lockstep with no duration
    limit, so the graph is still running when a late match completes; not those only a robot's graph
    publishes), each get its messages."""
    graph_nodes = set(NODES)
    published = sorted(name for name in topic_types() if set(BY_NAME[name].publishers) & graph_nodes
                       and BY_NAME[name].qos == 'stream' and EVERY_NODE not in BY_NAME[name].publishers
                       and not BY_NAME[name].robot)
    published.append('/diagnostics')
    specs = stack('mbdr', probe='viewer', overrides={'pure_pursuit': {'publish_cmd_vel': True}})
    with ForeignNode('viewer') as viewer, Graph(specs) as graph:
        for name in published:
            cls = message_class(BY_NAME[name].type)
            viewer.listen(name, cls, RVIZ.qos)
            viewer.listen(name, cls, ECHO_BEST_EFFORT.qos, key=name + '#best_effort')
        graph.start()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not all(viewer.get(n) and viewer.get(n + '#best_effort')
                                                      for n in published):
            graph.check_alive()
            time.sleep(0.1)
        silent = [n for n in published if not viewer.get(n)]
        silent_be = [n for n in published if not viewer.get(n + '#best_effort')]
        graph.stop()
    assert len(published) >= 15
    assert silent == [] and silent_be == []


def test_two_namespaced_stacks_in_one_domain_see_only_themselves():
    """robot1 and robot2, each the whole stack at wall-clock pace under its namespace (-r __ns:=...), one
    starting at x = 0 and one at x = 5 m: each one's odometry, references and commands come from its own
    nodes only, and nothing of either is on the root namespace's topics."""
    wall = {'diff_drive_sim': {'lockstep': False}}
    robots = {ns: stack('mbdr', probe=None, namespace=ns, overrides={
        'diff_drive_sim': {**wall['diff_drive_sim'], 'initial_pose.x': x}}) for ns, x in
        (('/robot1', 0.0), ('/robot2', 5.0))}
    with ForeignNode('viewer') as viewer, \
            Graph(robots['/robot1'], use_sim_time=False, lockstep=False) as one, \
            Graph(robots['/robot2'], domain=one.domain, use_sim_time=False, lockstep=False) as two:
        for ns in robots:
            viewer.listen(f'{ns}/odom', message_class('nav_msgs/msg/Odometry'), RVIZ.qos)
        viewer.listen('/odom', message_class('nav_msgs/msg/Odometry'), RVIZ.qos)
        one.start()
        two.start()
        node = viewer.node

        def counts():
            return {(ns, t): len(node.get_publishers_info_by_topic(f'{ns}{t}')) for ns in robots
                    for t in ('/odom', '/wheel_speed_ref', '/left/voltage_cmd', '/sensor/pose')}
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and (min(len(viewer.get(f'{ns}/odom')) for ns in robots) < 20
                                               or 0 in counts().values()):
            one.check_alive()
            two.check_alive()
            time.sleep(0.1)
        time.sleep(1.0)        # a crossing would show by now: every node of both stacks is up and publishing
        counts = counts()
        nodes = set(node.get_fully_qualified_node_names())
        odom = {ns: viewer.get(f'{ns}/odom') for ns in robots}
        root = viewer.get('/odom')
        one.stop()
        two.stop()
    assert set(counts.values()) == {1}, counts            # one publisher each: its own stack's
    assert {f'{ns}/{n}' for ns in robots for n in NODES} <= nodes
    assert len(odom['/robot1']) >= 20 and len(odom['/robot2']) >= 20
    assert all(abs(m.pose.pose.position.x) < 1.0 for m in odom['/robot1'])
    assert all(abs(m.pose.pose.position.x - 5.0) < 1.0 for m in odom['/robot2'])
    assert root == []


# For each node: a parameter of its own installed file, a value other than that file's, and the line the
# node logs at start-up that shows which value it took.
OWN_PARAMETER = {
    'diff_drive_sim': ('lockstep', 'false', 'real-time simulation'),
    'sensor_gate': ('pattern.kind', 'random', 'pattern random'),
    'pure_pursuit': ('desired_linear_vel', '0.04', 'at 0.04 m/s'),
    'left_wheel_controller': ('strategy', 'ic', 'ic controller for left_wheel_joint'),
    'cmd_vel_bridge': ('cmd_vel_timeout', '0.7', 'timeout 0.7 s'),
}


def started_line(spec, args: list[str], line: str) -> list[str]:
    """Start the installed executable of ``spec`` with ``args``, until it logs ``line`` (30 s at most) or
    exits; then SIGINT; its stderr lines."""
    proc = start(spec.package, spec.executable, ros_env(), *args)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stderr.readline, '')), daemon=True)
    reader.start()
    deadline = time.monotonic() + 30
    while not any(line in ln for ln in lines) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=30)
    reader.join(timeout=5)
    return lines


@pytest.mark.parametrize('wheel', ['left', 'right'])
def test_a_wheel_controller_named_for_its_wheel_drives_that_wheel_on_the_installed_files(wheel, tmp_path,
                                                                                       monkeypatch):
    """`ros2 run dr_ugv_control wheel_controller --ros-args -r __node:=right_wheel_controller
    --params-file <installed files>`: the right wheel, as its name says (the files name no node)."""
    name = f'{wheel}_wheel_controller'
    spec = next(s for s in stack() if s.name == name)
    args = ['-r', f'__node:={name}']
    for f in params_files(name):
        args += ['--params-file', str(resolve(f))]
    monkeypatch.chdir(tmp_path)
    lines = started_line(spec, args, 'controller for')
    assert any(f'mbdr controller for {wheel}_wheel_joint' in ln for ln in lines), ''.join(lines)


@pytest.mark.parametrize('name', sorted(OWN_PARAMETER))
def test_p_on_the_command_line_beats_the_installed_params_file(name, tmp_path, monkeypatch):
    """`ros2 run <pkg> <exe> --ros-args --params-file <installed> -p name:=value` gives value: rcl lets a
    named section of a params file beat -p, and the installed files have none (their sections are /**)."""
    spec = next(s for s in stack(nodes=tuple(OWN_PARAMETER)) if s.name == name)
    parameter, value, line = OWN_PARAMETER[name]
    args = ['-r', f'__node:={name}']
    for f in params_files(name):
        args += ['--params-file', str(resolve(f))]
    args += ['-p', f'{parameter}:={value}']
    monkeypatch.chdir(tmp_path)
    lines = started_line(spec, args, line)
    assert any(line in ln for ln in lines), ''.join(lines)


def test_a_run_under_a_namespace_records_its_topics_there_and_analyses_to_the_same_figures(tmp_path):
    """The whole run (nodes, recorder, runner) under /robot1: the bag holds /robot1/odom, …, says its
    namespace, is verified complete, and gives the very figures of the same run in the root namespace."""
    scn = small_h(tmp_path, name='small_h')(strategy='ic', N=3, sensor={'kind': 'random', 'p_loss': 0.2})
    root = run_scenario(scn, tmp_path / 'root', duration=20.0)
    spaced = run_scenario(scn, tmp_path / 'robot1', duration=20.0, namespace='/robot1')
    assert (root.outcome, root.periods) == (spaced.outcome, spaced.periods) == ('duration_limit', 200)
    bag = open_bag(tmp_path / 'robot1')
    assert bag.namespace == '/robot1' and bag.topics['/odom'].name == '/robot1/odom'
    assert bag.topics['/clock'].name == '/clock'
    a, b = (dataclasses.asdict(analyze(tmp_path / n).report) for n in ('root', 'robot1'))
    assert b['complete'] and a.pop('bag') != b.pop('bag')
    assert a == b


@pytest.mark.parametrize('namespace', ['/robot1', '/fleet/robot_2', 'robot1', '/1robot', '/robot 1', '/a//b',
                                       '/robot1/', '/~', '/a-b', '/_x'])
def test_the_namespace_option_takes_what_rcl_takes(namespace):
    """`scenario run --namespace` against rcl's own rule (rclpy.validate_namespace); '/' is the default."""
    import argparse

    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    from dr_ugv_experiments.scenario_commands import _namespace
    try:
        rcl = validate_namespace(namespace)
    except InvalidNamespaceException:
        rcl = False
    try:
        ours = _namespace(namespace) == namespace
    except argparse.ArgumentTypeError:
        ours = False
    assert ours == rcl
