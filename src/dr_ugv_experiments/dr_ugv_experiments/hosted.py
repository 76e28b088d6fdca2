"""A graph's nodes in one ``graph_host`` process (nodes/graph_host.py), each seen by :class:`~.graph.Graph`
as a process of its own: :class:`HostedNode` has the part of ``subprocess.Popen`` the graph uses (poll,
returncode, send_signal, wait, kill, pid). SIGINT or SIGTERM to a hosted node is its stop (``stop NAME`` on
the host's standard input); its exit code is the one the host says when the node ends; any other signal
goes to the host, which ends every node.

The host is graph_host's ``main`` in a child of multiprocessing's fork server, which has imported
graph_host and the node modules of the first graph once: a graph then starts without a Python start-up,
the ROS wheels' re-exec and the imports (about half a second of CPU a run, docs/performance.md). The fork
server is a process of its own, without threads (this process has a DDS participant, whose threads a fork
of it would not have). A host stops its nodes when the process that started it ends, as a node process
does (:func:`~.graph.die_with_parent`). As with any multiprocessing start, a script that starts a hosted
graph guards its own work with ``if __name__ == '__main__'`` (each host imports the main module).
"""
from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Callable
from multiprocessing import reduction
from pathlib import Path

__all__ = ['Host', 'HostedNode']


class Host:
    """The graph_host process of the nodes ``commands`` (name -> (package, executable, command line)); it
    inherits the descriptors ``held`` (a domain claim's lock)."""

    def __init__(self, commands: dict[str, tuple[str, str, list[str]]], folder: Path, env: dict[str, str],
                 preexec_fn: Callable[[], None], stderr, held: tuple[int, ...] = ()):
        nodes = folder / 'hosted_nodes.json'
        nodes.write_text(json.dumps([{'name': name, 'package': package, 'executable': exe, 'command': command}
                                     for name, (package, exe, command) in commands.items()]))
        self.proc = ForkedHost(nodes, [(package, exe) for package, exe, _ in commands.values()], env,
                               preexec_fn, stderr, held)
        self.codes: dict[str, int] = {}
        self.changed = threading.Condition()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            verb, _, rest = line.strip().partition(' ')
            name, _, code = rest.rpartition(' ')
            if verb == 'exit' and name:
                with self.changed:
                    self.codes[name] = int(code)
                    self.changed.notify_all()
        self.proc.wait()
        with self.changed:
            self.changed.notify_all()

    def code(self, name: str) -> int | None:
        """The node's exit code; the host's if the host ended before the node did (None: running)."""
        with self.changed:
            if name in self.codes:
                return self.codes[name]
            return self.proc.returncode if not self.reader.is_alive() else None

    def command(self, line: str) -> None:
        try:
            self.proc.stdin.write(line + '\n')
            self.proc.stdin.flush()
        except (BrokenPipeError, ValueError):     # the host has ended
            pass

    def wait(self, timeout: float | None = None) -> None:
        """Wait until the host process has ended (subprocess.TimeoutExpired after ``timeout``)."""
        self.proc.wait(timeout)
        self.reader.join()


class ForkedHost:
    """graph_host's main on the nodes file ``nodes``, in a child of the fork server (:func:`_fork_server`),
    with ``env`` as its environment, ``setup`` called first (as a Popen's ``preexec_fn``), ``stderr`` (a
    file) as its standard error and the descriptors ``held``: the part of ``subprocess.Popen`` (text mode,
    standard input and output piped) that :class:`Host` uses."""

    def __init__(self, nodes: Path, executables: list[tuple[str, str]], env: dict[str, str],
                 setup: Callable[[], None], stderr, held: tuple[int, ...]):
        into_r, into_w = os.pipe()
        out_r, out_w = os.pipe()
        # the host's lifeline: its write end is this process's only (the fork server's children keep the
        # server alive, so the server's end is no sign of this process's), and the host stops at its EOF
        life_r, self.lifeline = os.pipe()
        self.lock = threading.Lock()
        self.process = _fork_server(executables).Process(
            target=_host_main, name='graph_host', daemon=False,
            args=(str(nodes), env, setup, [_Passed(fd) for fd in (into_r, out_w, stderr.fileno())],
                  _Passed(life_r), [_Passed(fd) for fd in held]))
        try:
            self.process.start()
        finally:        # sent with the process: the child has its own
            for fd in (into_r, out_w, life_r):
                os.close(fd)
        self.stdin = open(into_w, 'w', encoding='utf-8')
        self.stdout = open(out_r, encoding='utf-8')

    @property
    def pid(self) -> int:
        return self.process.pid

    @property
    def returncode(self) -> int | None:
        return self.process.exitcode

    def poll(self) -> int | None:
        return self.process.exitcode

    def wait(self, timeout: float | None = None) -> int:
        self.process.join(timeout)
        if self.process.exitcode is None:
            raise subprocess.TimeoutExpired('graph_host', timeout)
        with self.lock:         # waited on by the host's reader and by the graph's stop
            if self.lifeline is not None:
                os.close(self.lifeline)
                self.lifeline = None
        return self.process.exitcode

    def send_signal(self, sig: int) -> None:
        if self.process.exitcode is None:
            os.kill(self.process.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class _Passed:
    """A file descriptor sent to the forked host with its process (multiprocessing's own way)."""

    def __init__(self, fd: int):
        self.fd = fd

    def __reduce__(self):
        return _received, (reduction.DupFd(self.fd),)


def _received(dup) -> int:
    return dup.detach()


_server = None


def _fork_server(executables: list[tuple[str, str]]):
    """multiprocessing's forkserver context; the first call makes it (its server starts on the first fork)
    with graph_host and the node modules of ``executables`` (package, console script) to import: those of
    the first graph, which later graphs share (another node's module is imported where it is built)."""
    global _server
    if _server is None:
        from dr_ugv_experiments.nodes.graph_host import console_script
        _server = multiprocessing.get_context('forkserver')
        _server.set_forkserver_preload(['dr_ugv_experiments.nodes.graph_host', *sorted(
            {console_script(package, exe).module for package, exe in executables})])
    return _server


def _host_main(nodes: str, env: dict[str, str], setup: Callable[[], None], stdio: list[int], lifeline: int,
               held: list[int]) -> None:
    """The forked host: its environment and standard streams as a process of its own would have them (the
    domain's lock ``held`` open until it exits), SIGTERM (the stop of every node) when the process that
    started it has ended (EOF on ``lifeline``), then graph_host's main."""
    setup()
    threading.Thread(target=_stop_at_eof, args=(lifeline,), daemon=True).start()
    os.environ.clear()
    os.environ.update(env)
    for fd, target in zip(stdio, (0, 1, 2), strict=True):
        os.dup2(fd, target)
        os.close(fd)
    sys.stdin = open(0, encoding='utf-8', closefd=False)
    sys.stdout = open(1, 'w', encoding='utf-8', closefd=False)
    sys.stderr = open(2, 'w', encoding='utf-8', buffering=1, closefd=False)
    from dr_ugv_experiments.nodes import graph_host
    sys.exit(graph_host.main([nodes]))


def _stop_at_eof(fd: int) -> None:
    while os.read(fd, 1):
        pass
    os.kill(os.getpid(), signal.SIGTERM)


class HostedNode:
    """One node of a :class:`Host`, as a process."""

    def __init__(self, host: Host, name: str):
        self.host, self.name = host, name

    @property
    def pid(self) -> int:
        return self.host.proc.pid

    @property
    def returncode(self) -> int | None:
        return self.host.code(self.name)

    def poll(self) -> int | None:
        return self.host.code(self.name)

    def send_signal(self, sig: int) -> None:
        if sig in (signal.SIGINT, signal.SIGTERM):
            self.host.command(f'stop {self.name}')
        else:
            self.host.proc.send_signal(sig)

    def wait(self, timeout: float | None = None) -> int:
        with self.host.changed:
            if not self.host.changed.wait_for(lambda: self.host.codes.get(self.name) is not None
                                              or not self.host.reader.is_alive(), timeout):
                raise subprocess.TimeoutExpired(self.name, timeout)
        return self.poll()

    def kill(self) -> None:
        self.host.proc.kill()
