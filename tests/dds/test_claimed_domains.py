"""Runs started at the same moment on one machine, as two terminals or two CI jobs start them: each claims
its own DDS domain, so each bag holds its own graph only and gives the figures of the same run alone. The
two-run case has pids equal mod 10, which shared one domain when domains were derived from the pid."""
import json
import re
import subprocess
import sys
from pathlib import Path

from conftest import small_h

DR_UGV = Path(sys.executable).with_name('dr-ugv')


def scenario(folder: Path) -> Path:
    small_h(folder, name='small_h', strategy='ic', N=3, duration_limit=12.0,
            sensor={'kind': 'random', 'p_loss': 0.2, 'seed': 3})
    return folder / 'small.yaml'


def start(scn: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([str(DR_UGV), 'scenario', 'run', str(scn), '--out', str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def figures(bag: Path) -> dict:
    out = subprocess.run([str(DR_UGV), 'bag', 'report', str(bag), '--json'], capture_output=True, text=True,
                         check=True).stdout
    run, = json.loads(out)['runs']
    assert run.pop('bag') == str(bag)
    return run


def finish(procs: dict[Path, subprocess.Popen]) -> None:
    for bag, proc in procs.items():
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, f'{bag}: {err[-2000:]}'


def start_with_equal_pid_mod_10(scn: Path, first: subprocess.Popen, out: Path) -> subprocess.Popen:
    """Start a run whose pid equals ``first``'s mod 10: advance the pid counter with `true` until the next pid
    should be one, then start; retried (killing the misfit) while other processes take that pid."""
    for _ in range(50):
        while (subprocess.Popen(['true']).pid + 1) % 10 != first.pid % 10:
            pass
        proc = start(scn, out)
        if proc.pid % 10 == first.pid % 10:
            return proc
        proc.kill()
        proc.wait()
    raise AssertionError('could not get a pid equal mod 10')


def test_runs_started_at_once_never_share_a_domain_and_give_the_figures_of_a_run_alone(tmp_path):
    scn = scenario(tmp_path)
    alone = tmp_path / 'alone'
    finish({alone: start(scn, alone)})
    reference = figures(alone)
    assert reference['complete'] and reference['outcome'] == 'duration_limit'

    a = start(scn, tmp_path / 'pair_a')
    b = start_with_equal_pid_mod_10(scn, a, tmp_path / 'pair_b')
    finish({tmp_path / 'pair_a': a, tmp_path / 'pair_b': b})
    four = {tmp_path / f'four_{i}': None for i in range(4)}
    four = {bag: start(scn, bag) for bag in four}
    finish(four)
    for bag in [tmp_path / 'pair_a', tmp_path / 'pair_b', *four]:
        assert figures(bag) == reference, bag


def test_a_domain_another_graph_is_on_is_refused_and_the_run_moves_to_a_fresh_one(tmp_path, monkeypatch):
    """Another graph on the domain a run was given (a plain rclpy node of a name this graph does not have;
    a second `recorder`, as another run of this stack would bring): the simulator refuses the domain with
    one line naming the intruder as soon as discovery shows it (before t_0, or while the run goes on), and
    the run, started again on a freshly claimed domain, gives the figures of the same run alone. The first
    claim is the test's own domain, with the neighbour on it."""
    from neighbours import ForeignNode

    from dr_ugv_experiments import runner
    from dr_ugv_experiments.domains import DomainClaim
    from dr_ugv_experiments.graph import domain_id
    from dr_ugv_experiments.runner import run_scenario

    make = small_h(tmp_path, name='small_h', duration_limit=60.0)     # long enough to meet the neighbour
    alone = run_scenario(make(), tmp_path / 'alone')
    real, given = runner.claim_domain, []

    def crowded_first():
        given.append(domain_id() if not given else None)
        return DomainClaim(given[0], None) if len(given) == 1 else real()
    monkeypatch.setattr(runner, 'claim_domain', crowded_first)
    for intruder in ('someone_elses_node', 'recorder'):
        given.clear()
        with ForeignNode(intruder):
            result = run_scenario(make(), tmp_path / intruder)
        assert result.outcome == alone.outcome and len(given) == 2
        assert re.search(f'another graph shares DDS domain {domain_id()} (before t_0|during the run): its '
                         f'node\\(s\\) {intruder} \\(', result.retried), result.retried
        assert (tmp_path / f'{intruder}.first-attempt').is_dir()
        assert figures(tmp_path / intruder) == figures(tmp_path / 'alone')
