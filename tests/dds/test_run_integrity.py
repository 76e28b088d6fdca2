"""Run integrity over DDS: the same scenario gives the same bag and figures on a quiet and on a loaded
machine; a node killed mid-run aborts the run, whose bag keeps (and proves) what was published before the
fault and says it was aborted; nothing is left running."""
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from dr_ugv_analysis import analyze
from dr_ugv_bag import IncompleteBagError, NotABagError, salvage
from dr_ugv_bag.comparison import compare_bags
from dr_ugv_experiments import runner
from dr_ugv_experiments.domains import claim_domain
from dr_ugv_experiments.graph import NODES
from dr_ugv_experiments.runner import RunError, run_scenario

from conftest import small_h


@pytest.fixture(scope='module')
def scenario(tmp_path_factory):
    return small_h(tmp_path_factory.mktemp('scenario'), name='integrity', strategy='mbdr', N=3,
                   disturbance={'amplitude': 0.3, 'omega': 0.2}, sensor={'kind': 'random', 'p_loss': 0.2})


def graph_processes(domain: int) -> list[int]:
    """Pids of the processes that run on DDS domain ``domain`` (their ROS_DOMAIN_ID)."""
    pids = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            env = (entry / 'environ').read_bytes().split(b'\0')
        except (OSError, ValueError):
            continue
        if f'ROS_DOMAIN_ID={domain}'.encode() in env and int(entry.name) != os.getpid():
            pids.append(int(entry.name))
    return pids


def busy_loops(n: int = 2) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]


def test_both_cores_busy_the_bag_and_its_figures_are_identical(scenario, tmp_path):
    scn = scenario()
    run_scenario(scn, tmp_path / 'quiet')
    loops = busy_loops()
    try:
        run_scenario(scn, tmp_path / 'loaded')
    finally:
        for p in loops:
            p.kill()
    quiet, loaded = analyze(tmp_path / 'quiet').report, analyze(tmp_path / 'loaded').report
    assert quiet.complete and loaded.complete and quiet.goal_reached
    assert {k: v for k, v in vars(quiet).items() if k != 'bag'} == \
        {k: v for k, v in vars(loaded).items() if k != 'bag'}
    assert compare_bags(tmp_path / 'quiet', tmp_path / 'loaded') == []


@pytest.mark.parametrize('victim', [*NODES, 'recorder'])
def test_a_node_killed_mid_run_aborts_it_and_the_bag_keeps_what_was_published(scenario, tmp_path,
                                                                                monkeypatch, victim):
    claim = claim_domain()
    domain = claim.id
    monkeypatch.setattr(runner, 'claim_domain', lambda: claim)
    scn = scenario(path='package://dr_ugv_pursuit/paths/h_path.yaml')     # the full H: a long run
    bag = tmp_path / 'bag'
    killed = []

    def kill_mid_run() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            mcap = bag / 'bag_0.mcap'
            if mcap.exists() and mcap.stat().st_size > 300_000:      # a few chunks: well into the run
                for pid in graph_processes(domain):
                    if f'__node:={victim}'.encode() in Path(f'/proc/{pid}/cmdline').read_bytes():
                        os.kill(pid, signal.SIGKILL)
                        killed.append(pid)
            time.sleep(0.02)
    thread = threading.Thread(target=kill_mid_run)
    thread.start()
    with pytest.raises(RunError, match=f'{victim} exited with -9: killed by SIGKILL') as err:
        run_scenario(scn, bag)
    thread.join()
    assert killed and graph_processes(domain) == []                    # nothing left running
    if victim == 'recorder':
        assert 'try dr-ugv bag salvage' in str(err.value)
        with pytest.raises(NotABagError):
            analyze(bag)
        salvage(bag)
        with pytest.raises(IncompleteBagError, match='no run outcome'):
            analyze(bag)
        return
    assert 'marked aborted' in str(err.value)
    with pytest.raises(IncompleteBagError, match=f'run aborted: {victim} exited with -9'):
        analyze(bag)
    report = analyze(bag, allow_incomplete=True).report
    assert report.outcome == 'aborted' and not report.complete
    # Every node that lived reported, and the bag holds all it published; only the victim is unaccounted.
    assert f'no publish counts from /{victim}' in report.defects
    assert not [d for d in report.defects if 'published' in d and 'recorded' in d]
    assert report.duration_s > 5                                       # the periods before the fault
