"""graph_host: it builds each node as that node's own executable does, and a hosted graph is one process."""
import fcntl
import importlib
import os
from importlib.metadata import distribution
from pathlib import Path

import pytest

from dr_ugv_bringup.stack import NODE_TABLE, stack
from dr_ugv_experiments.domains import claim_domain, run_dir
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


def _parent(pid: int) -> int:
    return int(Path(f'/proc/{pid}/stat').read_text().rpartition(')')[2].split()[1])


def _locked(path: Path) -> bool:
    fd = os.open(path, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        return True
    finally:
        os.close(fd)


def test_a_hosted_graph_is_one_forked_host_that_holds_its_domain_and_whose_nodes_stop_cleanly():
    """One process for the graph, forked by multiprocessing's fork server of this process (with graph_host
    and the nodes' modules imported there), which holds the domain's claim until it has exited."""
    claim = claim_domain()
    lock = run_dir() / f'{claim.id}.lock'
    with Graph(stack('ic', 3, probe=None), domain=claim, hosted=True) as graph:
        graph.start()
        claim.release()                                 # this process lets go: the host holds the claim
        pids = {graph.pid(name) for name in graph.names}
        assert len(pids) == 1
        pid = pids.pop()
        server = Path(f'/proc/{_parent(pid)}/cmdline').read_bytes()
        assert b'multiprocessing.forkserver' in server and _parent(_parent(pid)) == os.getpid()
        assert all(graph.alive(name) for name in graph.names)
        assert _locked(lock)
        results = graph.stop()
    assert {name: r.returncode for name, r in results.items()} == {name: 0 for name in results}
    assert not _locked(lock)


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
