"""Many scenario runs at once, on Dask distributed: each run is a task that starts its own node graph.

A lockstep graph keeps both cores only partly busy (every period is a chain of hand-offs), so two graphs
side by side finish a grid sooner; their figures are the same as one after the other (lockstep). Each run
claims a DDS domain of its own (:mod:`.domains`), so that graphs running at the same time never meet.
``jobs = 1`` runs in this process, without Dask. What a run's bag is for (its analysis, say) can be done
in the worker right after the run (``then``), beside the next runs.
"""
from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from dr_ugv_experiments.runner import RunError, RunResult, run_scenario
from dr_ugv_experiments.scenario import Scenario

__all__ = ['run_all', 'local_cluster']

PROGRESS_TOPIC = 'dr-ugv-progress'
# Dask's statistical profiler walks every thread's stack every 10 ms in each worker: a tenth of a core
# per worker here (py-spy), taken from the node graphs beside it. Nobody reads its profiles here; nor its
# event-loop tick (every 20 ms), system monitor (500 ms) and memory monitor (100 ms), for a dashboard there
# is not, nor does work stealing move tasks that last seconds: a cluster idle between tasks then takes
# 0.17 CPU s per 10 s instead of 0.95 (scheduler and two workers, this machine, 2026-12-18).
WORKER_CONFIG = {'distributed.worker.profile.enabled': False,
                 'distributed.admin.tick.interval': '1s',
                 'distributed.admin.system-monitor.interval': '10s',
                 'distributed.worker.memory.monitor-interval': '1s',
                 'distributed.scheduler.work-stealing': False,
                 # a cluster whose workers are all gone fails its tasks after this instead of waiting forever
                 'distributed.scheduler.no-workers-timeout': '120s',
                 # a daemonic process may not start processes, and a run's graph host is a child of the
                 # worker's fork server (hosted.py); the nanny still ends its worker when the cluster closes
                 'distributed.worker.daemon': False}


def local_cluster(workers: int, log: Path | None = None):
    """A Dask LocalCluster of ``workers`` single-thread worker processes, quiet, without dashboard or
    profiler. With ``log``, whatever Dask says goes there, not to the terminal: the workers' (and their
    nannies') stderr, and this process's ``distributed`` loggers (the scheduler runs here)."""
    import dask
    from distributed import LocalCluster
    with dask.config.set(WORKER_CONFIG), _stderr_into(log):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
    if log is not None:
        here = logging.getLogger('distributed')
        handler = logging.FileHandler(log)
        handler.setFormatter(logging.Formatter('%(asctime)s %(name)s %(levelname)s: %(message)s'))
        here.handlers, here.propagate = [handler], False
    return cluster


@contextmanager
def _stderr_into(log: Path | None):
    """File descriptor 2 of this process on ``log`` while the block runs (the processes it starts keep it)."""
    if log is None:
        yield
        return
    log.parent.mkdir(parents=True, exist_ok=True)
    saved = os.dup(2)
    with open(log, 'a') as f:
        os.dup2(f.fileno(), 2)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def run_all(runs: Sequence[tuple[str, Scenario, Path]], jobs: int, realtime: bool = False,
            done: Callable[[int, str, Any], None] | None = None,
            then: Callable[[RunResult], Any] | None = None,
            progress: Callable[[int, float | None], None] | None = None, hosted: bool = False,
            log: Path | None = None) -> list[Any]:
    """Run each (name, scenario, bag) and return the results in the order given; ``done(i, name, result)``
    is called as each one finishes, ``progress(i, t)`` as run i starts (t None) and as it goes (t: the
    simulated time reached, s). With ``then``, a run's result is ``then(its RunResult)``, computed where
    the run ran. ``hosted``: each run's nodes in one graph_host process (run_scenario; two hosts side by
    side advance about 2.3x faster than two graphs of a process per node, a host alone 1.1x). A run that
    fails costs that run only: its result is its :class:`~.runner.RunError` (``then`` is not applied), and
    the other runs go on. ``log``: where Dask's own messages go (:func:`local_cluster`)."""
    done = done or (lambda i, name, result: None)
    then = then or _same
    progress = progress or (lambda i, t: None)
    if jobs <= 1 or len(runs) <= 1:
        results = []
        for i, (name, scn, bag) in enumerate(runs):
            progress(i, None)
            results.append(_one(then, scn, bag, realtime, hosted, lambda t, i=i: progress(i, t)))
            done(i, name, results[-1])
        return results
    from distributed import Client, as_completed
    with local_cluster(min(jobs, len(runs)), log) as cluster, Client(cluster) as client:
        # the workers' progress comes as Dask events, handled on the client's event loop
        client.subscribe_topic(PROGRESS_TOPIC, lambda event: progress(*event[1]))
        futures = {client.submit(_run_on_worker, i, scn, bag, realtime, hosted, then,
                                 pure=False): i for i, (_, scn, bag) in enumerate(runs)}
        results: dict[int, Any] = {}
        for future in as_completed(futures):
            i = futures[future]
            results[i] = future.result()
            done(i, runs[i][0], results[i])
    return [results[i] for i in range(len(runs))]


def _same(result: RunResult) -> RunResult:
    return result


def _one(then: Callable[[RunResult], Any], scn: Scenario, bag: Path, realtime: bool, hosted: bool,
         progress: Callable[[float], None]) -> Any:
    """``then`` of one run's result, or the run's RunError (returned, not raised: one run's failure is
    reported beside the others, and Dask logs no traceback for it)."""
    try:
        result = run_scenario(scn, bag, realtime=realtime, hosted=hosted, progress=progress)
    except RunError as err:
        return err
    return then(result)


def _run_on_worker(i: int, scn: Scenario, bag: Path, realtime: bool, hosted: bool,
                   then: Callable[[RunResult], Any]) -> Any:
    """Run i in a Dask worker (the run claims its domain)."""
    from distributed import get_worker
    worker = get_worker()
    worker.log_event(PROGRESS_TOPIC, (i, None))
    return _one(then, scn, bag, realtime, hosted, lambda t: worker.log_event(PROGRESS_TOPIC, (i, t)))
