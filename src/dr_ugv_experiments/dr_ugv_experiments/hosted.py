"""A graph's nodes in one ``graph_host`` process (nodes/graph_host.py), each seen by :class:`~.graph.Graph`
as a process of its own: :class:`HostedNode` has the part of ``subprocess.Popen`` the graph uses (poll,
returncode, send_signal, wait, kill, pid). SIGINT or SIGTERM to a hosted node is its stop (``stop NAME`` on
the host's standard input); its exit code is the one the host says when the node ends; any other signal
goes to the host, which ends every node.
"""
from __future__ import annotations

import json
import signal
import subprocess
import threading
from collections.abc import Callable
from pathlib import Path

from dr_ugv_base.share import executable

__all__ = ['Host', 'HostedNode']


class Host:
    """The graph_host process of the nodes ``commands`` (name -> (package, executable, command line)); it
    inherits the descriptors ``held`` (a domain claim's lock)."""

    def __init__(self, commands: dict[str, tuple[str, str, list[str]]], folder: Path, env: dict[str, str],
                 preexec_fn: Callable[[], None], stderr, held: tuple[int, ...] = ()):
        nodes = folder / 'hosted_nodes.json'
        nodes.write_text(json.dumps([{'name': name, 'package': package, 'executable': exe, 'command': command}
                                     for name, (package, exe, command) in commands.items()]))
        host = executable('dr_ugv_experiments', 'graph_host')
        self.proc = subprocess.Popen([str(host), str(nodes)], env=env,
                                     preexec_fn=preexec_fn, pass_fds=held, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE,
                                     stderr=stderr, text=True)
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
