"""How node processes stop: a signal ends the spin between callbacks, never inside one; the teardown
watchdog ends a process whose teardown hangs, even one holding the GIL; a graph's processes die with their
runner; a process that ignores the stop is aborted with its stack. Each case runs a small script in a child
process, as the nodes run."""
import os
import signal
import subprocess
import sys
import textwrap
import time

from dr_ugv_bringup.stack import NodeSpec
from dr_ugv_experiments.graph import ABORT_WAIT_S, Graph

NODE = textwrap.dedent('''
    import ctypes, os, signal, sys, time
    from rclpy.node import Node
    from dr_ugv_ros.node import run_node

    class Node_(Node):
        def __init__(self):
            super().__init__('stop_probe')
            self.create_timer(0.05, self.period)

        def period(self):
            print('start', flush=True)
            os.kill(os.getpid(), signal.SIGINT)     # the signal comes in the middle of the callback
            time.sleep(0.3)
            print('end', flush=True)

        def on_teardown(self):
            if sys.argv[1] == 'hang':
                ctypes.CDLL(None).sleep(60)         # a C call that releases the GIL, as a hung rcl teardown
            if sys.argv[1] == 'hang-gil':
                ctypes.PyDLL(None).sleep(60)        # one that keeps it

    sys.exit(run_node(Node_, [sys.argv[0]]))
''')


def run_script(tmp_path, mode: str) -> tuple[subprocess.CompletedProcess, float]:
    script = tmp_path / 'node.py'
    script.write_text(NODE)
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, str(script), mode], env=Graph([]).env(), capture_output=True,
                          text=True, timeout=60)
    return proc, time.monotonic() - t0


def test_a_signal_inside_a_callback_lets_it_finish_and_the_node_exits_cleanly(tmp_path):
    proc, _ = run_script(tmp_path, 'clean')
    assert proc.returncode == 0, proc.stderr
    # the callback that received SIGINT completed, and no other callback ran after it
    assert proc.stdout.split() == ['start', 'end'], proc.stdout


def test_a_teardown_that_hangs_ends_after_the_watchdog_with_its_stack(tmp_path):
    proc, took = run_script(tmp_path, 'hang')
    assert proc.returncode == 0 and 5.0 <= took < 10.0, (proc.returncode, took)
    assert 'DDS teardown did not finish in 5.0 s' in proc.stderr and 'in on_teardown' in proc.stderr, \
        proc.stderr


def test_a_teardown_that_hangs_holding_the_gil_ends_after_twice_that_with_its_stack(tmp_path):
    proc, took = run_script(tmp_path, 'hang-gil')
    assert proc.returncode == 1 and 10.0 <= took < 30.0, (proc.returncode, took)
    assert 'Timeout (0:00:10)!' in proc.stderr and 'in on_teardown' in proc.stderr, proc.stderr


PARENT = textwrap.dedent('''
    import subprocess, sys, time
    from dr_ugv_experiments.graph import die_with_parent
    child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)'],
                             preexec_fn=die_with_parent)
    print(child.pid, flush=True)
    time.sleep(120)
''')


def alive(pid: int) -> bool:
    """Running, not a zombie (an orphan whose new parent does not reap it stays one)."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


def test_a_node_process_dies_with_its_runner():
    parent = subprocess.Popen([sys.executable, '-c', PARENT], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    assert alive(child)
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 10
    while alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(child)


HOSTING = textwrap.dedent('''
    import time
    from dr_ugv_bringup.stack import stack
    from dr_ugv_experiments.graph import Graph
    graph = Graph(stack('ic', 3, probe=None), hosted=True).start()
    print(graph.pid('diff_drive_sim'), flush=True)
    time.sleep(120)
''')


def test_a_hosted_graph_dies_with_its_runner():
    """Its host is a child of the runner's fork server, not of the runner, and the server outlives the
    runner while a host lives: the host stops at EOF on its lifeline, whose write end only the runner held.
    Killed at once, the runner most often dies while the host still builds its nodes."""
    parent = subprocess.Popen([sys.executable, '-c', HOSTING], stdout=subprocess.PIPE, text=True)
    host = int(parent.stdout.readline())
    try:
        assert alive(host)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        deadline = time.monotonic() + 15
        while alive(host) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not alive(host)
    finally:
        if alive(host):
            os.kill(host, signal.SIGKILL)


HUNG = textwrap.dedent('''
    import faulthandler, signal, sys, time
    faulthandler.enable()                       # as run_node does
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def stuck():
        print('ready', file=sys.stderr, flush=True)
        while True:
            time.sleep(0.01)

    stuck()
''')


def test_a_process_that_ignores_the_stop_gets_sigabrt_and_leaves_its_stack(tmp_path, monkeypatch):
    exe = tmp_path / 'lib' / 'fake' / 'hung'               # an installed package 'fake', as ament sees it
    exe.parent.mkdir(parents=True)
    exe.write_text(f'#!{sys.executable}\n{HUNG}')
    exe.chmod(0o755)
    marker = tmp_path / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'fake'
    marker.parent.mkdir(parents=True)
    marker.touch()
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{tmp_path}{os.pathsep}{os.environ["AMENT_PREFIX_PATH"]}')
    graph = Graph([NodeSpec('fake', 'hung', 'hung')], lockstep=False)
    graph.start()
    deadline = time.monotonic() + 20
    while 'ready' not in graph.stderr('hung') and time.monotonic() < deadline:
        time.sleep(0.05)
    t0 = time.monotonic()
    result = graph.stop(timeout=1.0)['hung']
    assert result.returncode == -signal.SIGABRT and time.monotonic() - t0 < 1.0 + ABORT_WAIT_S
    assert 'Fatal Python error: Aborted' in result.stderr and 'in stuck' in result.stderr, result.stderr
