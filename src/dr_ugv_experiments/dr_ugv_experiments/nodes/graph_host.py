"""graph_host: a lockstep graph's nodes in one process, each as its own process would run it.

The nodes share one rclpy context (one DDS participant), and each is built with its own command line as its
node arguments (``cli_args``, without the context's: so its parameters, remaps and name are those of
``ros2 run`` with the same arguments, as in a component container); all are served by one
:class:`~dr_ugv_ros.node.LeanExecutor` in the main thread, and each node that stops runs the stop sequence
of :func:`~dr_ugv_ros.node.run_node` (drain, report, teardown: :func:`~dr_ugv_ros.node.stop_node`, its node
destroyed, the shared context shut down once all have ended) on a thread of its own, with that function's
exit codes. Why: two lockstep graphs of six processes each, side by side on two cores, advance at about a
third of the speed of two such hosts, and one participant instead of six per host about 15 % faster again
(benchmarks/bench_composed.py); a period is a chain of hand-offs, and between processes (or threads) each
one is a wake-up on another CPU, between participants a trip through more of the DDS stack.

Usage: ``graph_host NODES.json``, a list of ``{"name", "package", "executable", "command"}`` (the command
line the node's own process would get; the node class is the one its package's console script runs).
Standard input takes ``stop NAME`` lines: that node's stop, as SIGINT is to its process; SIGINT and
SIGTERM stop every node. Standard output gets ``exit NAME CODE`` as each node ends (0; 1: an exception,
its traceback on stderr; 2: a bad parameter, at start-up; 75: it refused to start its work, see
:class:`~dr_ugv_ros.node.RetryElsewhere`). The host exits once every node has ended.
"""
from __future__ import annotations

import faulthandler
import functools
import json
import signal
import sys
import threading
import traceback
from importlib.metadata import entry_points
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from dr_ugv_ros.node import (
    EX_TEMPFAIL,
    LeanExecutor,
    RetryElsewhere,
    StopRequest,
    build_node,
    freeze_start_up,
    stop_node,
)

__all__ = ['main', 'node_class', 'console_script']

def node_class(package: str, executable: str):
    """The node class that ``package``'s console script ``executable`` runs (its main is made by
    dr_ugv_ros.node.node_main), and whether it reports its counts: read from the installed entry points."""
    main = console_script(package, executable).load()
    return main.node_class, main.report_counts


def console_script(package: str, executable: str):
    """The installed entry point of ``package``'s console script ``executable``."""
    for entry in _console_scripts().get(executable, []):
        if entry.dist is not None and entry.dist.name.replace('-', '_') == package:
            return entry
    raise LookupError(f'{package} installs no console script {executable!r}')


@functools.cache
def _console_scripts() -> dict[str, list]:
    """The installed console scripts by name, read once (each look-up would scan every distribution)."""
    scripts: dict[str, list] = {}
    for entry in entry_points(group='console_scripts'):
        scripts.setdefault(entry.name, []).append(entry)
    return scripts


class Host(LeanExecutor):
    """The graph's nodes on one executor in the main thread (a lockstep hop is then a call, not a thread
    hand-off: bench_composed.py); a node that leaves it (its stop, or a callback's exception) runs its
    stop sequence on a thread of its own while the others go on, and its exit line follows."""

    def __init__(self):
        super().__init__()
        self.context = rclpy.Context()      # the nodes' one participant; no arguments of its own
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.stops, self.nodes = {}, {}
        self.all_stopped = False        # SIGINT/SIGTERM came: a node built after it stops at once too
        self.lock = threading.Lock()
        self.stopping: list[threading.Thread] = []

    def said(self, line: str) -> None:
        with self.lock:
            print(line, flush=True)

    def build(self, entry: dict) -> None:
        """The node, served from then on (a node that fails to build exits at once)."""
        name = entry['name']
        cls, report = node_class(entry['package'], entry['executable'])
        built = build_node(functools.partial(cls, context=self.context, cli_args=entry['command'][1:],
                                             use_global_arguments=False), own_context=False)
        if built is None:       # a bad parameter, said on stderr
            self.said(f'exit {name} 2')
            return
        node, counts = built
        self.stops[name] = stop = StopRequest()
        stop.requested = self.all_stopped
        self.nodes[node] = name, counts, report
        self.add(node, stop)

    def leave(self, node, error: BaseException | None) -> None:
        thread = threading.Thread(target=self.stop_one, args=(node, error), name=self.nodes[node][0])
        self.stopping.append(thread)
        thread.start()

    def stop_one(self, node, error: BaseException | None) -> None:
        name, counts, report = self.nodes[node]
        code = 0
        if isinstance(error, RetryElsewhere):
            sys.stderr.write(f'[ERROR] [{name}]: {error}\n')
            code = EX_TEMPFAIL
        elif error is not None:       # what would end the node's process: its traceback, exit code 1
            trace = ''.join(traceback.format_exception(error))
            sys.stderr.write(f'[ERROR] [{name}]: {trace.strip().splitlines()[-1]}\n{trace}')
            code = 1
        try:
            stop_node(node, counts, report, own_context=False)
        except Exception:
            sys.stderr.write(f'[ERROR] [{name}]: {traceback.format_exc()}')
            code = code or 1
        self.said(f'exit {name} {code}')

    def read_commands(self) -> None:
        for line in sys.stdin:
            verb, _, name = line.strip().partition(' ')
            if verb == 'stop' and name in self.stops:
                self.stops[name].requested = True
                self.wake()

    def stop_all(self, *_) -> None:
        self.all_stopped = True
        for stop in self.stops.values():
            stop.requested = True
        self.wake()


def main(args: list[str] | None = None) -> int:
    args = sys.argv[1:] if args is None else args
    if len(args) != 1:
        print('usage: graph_host NODES.json', file=sys.stderr)
        return 2
    faulthandler.enable()
    host = Host()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, host.stop_all)
    # one at a time: a node's publish counting patches rclpy's Node while it is built
    for entry in json.loads(Path(args[0]).read_text()):
        host.build(entry)
    freeze_start_up()
    threading.Thread(target=host.read_commands, daemon=True).start()
    try:
        host.spin()     # in the main thread: the signal handlers run between its wake-ups
    except ExternalShutdownException:
        pass
    for thread in host.stopping:
        while thread.is_alive():        # joined in slices: the signal handlers run in this thread
            thread.join(0.2)
    rclpy.try_shutdown(context=host.context)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
