"""graph_host: it builds each node as that node's own executable does, and a hosted graph is one process."""
import importlib
from importlib.metadata import distribution
from pathlib import Path

import pytest

from dr_ugv_bringup.stack import NODE_TABLE, stack
from dr_ugv_experiments.graph import Graph
from dr_ugv_experiments.nodes.graph_host import node_class
from dr_ugv_ros import node

EXECUTABLES = sorted({(pkg, exe) for _, pkg, exe, _ in NODE_TABLE} | {('dr_ugv_bag', 'recorder')})


@pytest.mark.parametrize('package,executable', EXECUTABLES)
def test_the_host_builds_the_node_class_its_executable_runs(package, executable, monkeypatch):
    entry, = (e for e in distribution(package).entry_points
              if e.group == 'console_scripts' and e.name == executable)
    module = importlib.import_module(entry.value.split(':')[0])
    ran = {}

    def run_node(factory, args=None, report_counts=True):
        ran.update(factory=factory, report=report_counts)
        return 0
    monkeypatch.setattr(node, 'run_node', run_node)         # what the executable's main would run
    getattr(module, entry.value.split(':')[1])([])
    assert node_class(package, executable) == (ran['factory'], ran['report'])


def test_a_hosted_graph_is_one_graph_host_process_whose_nodes_stop_cleanly():
    with Graph(stack('ic', 3, probe=None), hosted=True) as graph:
        graph.start()
        pids = {graph.pid(name) for name in graph.names}
        assert len(pids) == 1
        command = Path(f'/proc/{pids.pop()}/cmdline').read_bytes().split(b'\0')
        assert command[0].endswith(b'/graph_host') or command[1].endswith(b'/graph_host')
        assert all(graph.alive(name) for name in graph.names)
        results = graph.stop()
    assert {name: r.returncode for name, r in results.items()} == {name: 0 for name in results}


def test_a_hosted_nodes_stderr_has_its_own_lines_and_the_hosts(tmp_path):
    """The host's own lines (a traceback of its main thread, which names no node) reach every node's
    stderr: a host that died at start-up says why in each node's log instead of nothing."""
    import tempfile

    from dr_ugv_experiments.graph import Graph
    graph = Graph([], domain=1)
    graph.host = object()
    err = tempfile.TemporaryFile(mode='w+')
    err.write('[INFO] [a]: up\n[INFO] [b]: up\nTraceback (most recent call last):\nValueError: x\n')
    graph.procs = {'a': (None, err), 'b': (None, err)}
    assert graph.stderr('a') == '[INFO] [a]: up\nTraceback (most recent call last):\nValueError: x\n'
    assert graph.stderr('b') == '[INFO] [b]: up\nTraceback (most recent call last):\nValueError: x\n'
    graph.procs.clear()
    graph.tmp.cleanup()
