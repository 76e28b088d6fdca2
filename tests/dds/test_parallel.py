"""Runs side by side on a local Dask cluster (scenario compare --jobs): each graph on its own DDS domains,
the same figures as one after the other, the results in the grid's order, each bag analysed where its run
ran."""
import os

import pytest

from dr_ugv_analysis import analyze
from dr_ugv_experiments.parallel import run_all

from conftest import small_h as make_small_h


@pytest.fixture(scope='module')
def small_h(tmp_path_factory):
    return make_small_h(tmp_path_factory.mktemp('scenario'), model='plant', duration_limit=40.0,
                        name='small_h')


def test_two_runs_at_once_give_the_figures_of_one_after_the_other(small_h, tmp_path):
    # as `scenario compare` runs them: side by side hosted, one after the other a process per node
    scenarios = [('mbdr', small_h(strategy='mbdr', N=3)), ('ic', small_h(strategy='ic', N=2))]
    figures = {}
    for jobs in (1, 2):
        runs = [(name, scn, tmp_path / f'j{jobs}' / name) for name, scn in scenarios]
        seen: list[str] = []
        told: dict[int, list] = {}
        results = run_all(runs, jobs, hosted=True, done=lambda i, name, result, seen=seen: seen.append(name),
                          then=lambda result: (result, analyze(result.bag).report, os.getpid()),
                          progress=lambda i, t, told=told: told.setdefault(i, []).append(t))
        # each run said it started, then how far it got, in order, never beyond its end
        for i, (result, _, _) in enumerate(results):
            assert told[i][0] is None and all(t is not None for t in told[i][1:]), told
            assert told[i][1:] == sorted(told[i][1:]) and all(t <= result.sim_time for t in told[i][1:])
        assert [r.bag for r, _, _ in results] == [bag.resolve() for _, _, bag in runs]
        assert sorted(seen) == ['ic', 'mbdr']
        assert all((pid == os.getpid()) == (jobs == 1) for _, _, pid in results)
        figures[jobs] = [report for _, report, _ in results]
    for one, two in zip(figures[1], figures[2], strict=True):
        assert one.complete and two.complete and one.outcome == two.outcome == 'duration_limit'
        for key in ('xte_rms_m', 'sensor_energy_J', 'motor_energy_J', 'completion_time_s', 'sensor_samples'):
            assert getattr(one, key) == getattr(two, key), key
