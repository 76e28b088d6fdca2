"""The points of a study on Dask distributed, in chunks whose runs advance together
(dr_ugv_experiments.batch), each point computed once: its figures are cached under the hash of everything they
depend on (the point's resolved scenario, the contents of its path file, the source of the code that computes
it: dr_ugv_experiments.fingerprint), each entry with a checksum of its key and figures, so an interrupted
study resumes with the points it lacks and a damaged or edited entry is computed again. A local cluster by
default; ``scheduler``: the address of a running one (its workers need dr-ugv installed). Progress with the
ETA on a tqdm bar. No ROS."""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from dr_ugv_experiments.fingerprint import run_key
from dr_ugv_experiments.scenario import Scenario
from dr_ugv_experiments.study.evaluate import FIGURES, evaluate_batch
from dr_ugv_experiments.study.spec import Point, Study

__all__ = ['point_key', 'run_study', 'cache_entry', 'cached_figures']
# At most this many points per task: their runs advance together (dr_ugv_experiments.batch) in one worker
# (13x the runs per second of one run after the other at 150, benchmarks/bench_study.py).
CONNECT_TIMEOUT_S = 10.0    # s: a scheduler given by address that has not answered by then is not there
CHUNK = 150
# At least this many chunks a worker (when there are points enough): an interrupted study keeps the chunks
# done, and a progress line comes as each one ends. Two, not more: a smaller chunk advances fewer runs
# together (the default study took 24 s at 2, 28 s at 4, on this 2-core machine).
CHUNKS_PER_WORKER = 2
MIN_CHUNK = 5


def point_key(scenario: Scenario) -> str:
    """The content hash of a point: what its figures depend on (:func:`~..fingerprint.run_key`; the
    analysis settings, QFT specs and frequency grid, are code)."""
    return run_key(scenario)[:24]


def _checksum(key: str, figures: dict) -> str:
    return hashlib.sha256(json.dumps([key, figures], sort_keys=True).encode()).hexdigest()


def cache_entry(key: str, figures: dict) -> str:
    """The text of a cache entry: the key, the figures and the checksum of both."""
    return json.dumps({'key': key, 'figures': figures, 'sha256': _checksum(key, figures)})


def cached_figures(path: Path, key: str) -> dict | str:
    """The figures of the cache entry ``path`` for point ``key``, or why it cannot be used: not JSON, not
    an entry, another key, a checksum that does not match (damaged or edited), figures missing."""
    try:
        entry = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return f'not a cache entry ({type(exc).__name__})'
    if not isinstance(entry, dict) or set(entry) != {'key', 'figures', 'sha256'} or \
            not isinstance(entry['figures'], dict):
        return 'not a cache entry (expected key, figures, sha256)'
    if entry['key'] != key:
        return f'the entry of another point ({str(entry["key"])[:24]!r})'
    if entry['sha256'] != _checksum(key, entry['figures']):
        return 'its checksum does not match its contents (damaged or edited)'
    if set(FIGURES) - set(entry['figures']):
        return 'figures missing'
    return entry['figures']


def _row(point: Point, key: str, figures: dict[str, Any]) -> dict[str, Any]:
    return {'point': point.index, 'question': point.question, 'strategy': point.strategy,
            **point.values, **figures, 'key': key}


def run_study(study: Study, out: Path, jobs: int | None = None, scheduler: str | None = None,
              on_row: Callable[[dict], None] | None = None) -> list[dict[str, Any]]:
    """Every point's row (the axes' values, the figures, its key), in the study's order; the computed
    ones are written to ``out/cache/<key>.json`` as they come."""
    cache = out / 'cache'
    scenarios = [study.scenario(p) for p in study.points]
    keys = [point_key(s) for s in scenarios]
    rows: dict[int, dict[str, Any]] = {}
    todo: dict[str, list[int]] = {}              # key -> the points that share it
    refused: dict[str, str] = {}
    for i, key in enumerate(keys):
        f = cache / f'{key}.json'
        got = cached_figures(f, key) if f.exists() else None
        if isinstance(got, dict):
            rows[i] = _row(study.points[i], key, got)
            continue
        if got is not None and key not in refused:
            refused[key] = got
            print(f'dr-ugv study: the cache entry {f}: {got}; computed again', file=sys.stderr)
        todo.setdefault(key, []).append(i)
    if todo:
        _compute(todo, scenarios, study, cache, rows, jobs, scheduler, on_row or (lambda row: None))
    return [rows[i] for i in range(len(study.points))]


def _say_progress(name: str, done: int, total: int, started: float) -> None:
    elapsed = time.monotonic() - started
    eta = elapsed * (total - done) / max(done, 1)
    print(f'{name}: {done}/{total} points ({100 * done / total:.0f} %), {elapsed:.0f} s, about {eta:.0f} s '
          'to go', file=sys.stderr, flush=True)


def _compute(todo: dict[str, list[int]], scenarios: list[Scenario], study: Study, cache: Path,
             rows: dict[int, dict], jobs: int | None, scheduler: str | None, on_row) -> None:
    from distributed import Client, as_completed
    from tqdm import tqdm

    from dr_ugv_experiments.parallel import local_cluster
    if scheduler:
        cluster = None
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError):
            raise TimeoutError(f'no Dask scheduler answered within {CONNECT_TIMEOUT_S:.0f} s') from None
    else:
        cluster = local_cluster(min(jobs or os.cpu_count() or 1, len(todo)), cache.parent / 'dask.log')
        client = Client(cluster)
    cache.mkdir(parents=True, exist_ok=True)     # once there is a cluster to fill it
    try:
        keys = list(todo)
        workers = max(1, len(client.scheduler_info()['workers']))
        size = min(CHUNK, max(MIN_CHUNK, math.ceil(len(keys) / (workers * CHUNKS_PER_WORKER))))
        chunks = [keys[i:i + size] for i in range(0, len(keys), size)]
        futures = {client.submit(evaluate_batch, [scenarios[todo[key][0]] for key in chunk],
                                 key=f'points-{chunk[0]}-{len(chunk)}', pure=False): chunk
                   for chunk in chunks}
        started, done = time.monotonic(), 0
        with tqdm(total=len(keys), unit='point', file=sys.stderr, desc=study.name, disable=None) as bar:
            for future in as_completed(futures):
                done += len(futures[future])
                if bar.disable:         # not a terminal: a line as each chunk ends, instead of the bar
                    _say_progress(study.name, done, len(keys), started)
                for key, figures in zip(futures[future], future.result(), strict=True):
                    tmp = cache / f'{key}.json.tmp'
                    tmp.write_text(cache_entry(key, figures))
                    tmp.replace(cache / f'{key}.json')        # whole or absent: safe to interrupt
                    for i in todo[key]:
                        rows[i] = _row(study.points[i], key, figures)
                        on_row(rows[i])
                    bar.update(1)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
