"""The batched runner (dr_ugv_experiments.batch) gives each run of a batch what the single-run offline runner
gives it, bit for bit (both call the same rules; where the batch still has its own, the wheel loops, it
rounds as the single run does), on random points of every strategy, loss pattern, disturbance, saturation
and unmodelled dynamics (an extra pole, a transport delay)."""
import numpy as np
import pytest

from dr_ugv_control.supervisor import LOST_IN_A_ROW, MAX_SAMPLE_AGE, default_max_age
from dr_ugv_experiments.batch import run_batch
from dr_ugv_experiments.offline import run_offline

from conftest import small_h

FIELDS = ('t', 'pose', 'speed', 'measured', 'reference', 'command', 'current', 'voltage', 'sampled',
          'running')


@pytest.fixture(scope='module')
def base(tmp_path_factory):
    return small_h(tmp_path_factory.mktemp('batch'), duration_limit=60.0, name='batch')


def random_points(base, n: int, seed: int):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        strategy = ['fast', 'ic', 'ic-realign', 'mbdr'][i % 4]
        g, tau = np.exp(rng.uniform(np.log(0.5), np.log(2.0), 2))
        kind = ['periodic', 'random', 'bursts'][rng.integers(3)]
        sensor = {'kind': kind, 'p_loss': float(rng.uniform(0, 0.5)) if kind != 'periodic' else 0.0,
                  'burst_stay': float(rng.uniform(0, 0.7)) if kind == 'bursts' else 0.0,
                  'energy_per_sample': 3.9e-3, 'idle_power': 0.01}
        out.append(base(strategy=strategy, N=int(rng.integers(1, 8)), seed=int(rng.integers(100)),
                        model={'num': [float(g * 0.1276)], 'den': [float(tau * 0.1235), 1.0]}, sensor=sensor,
                        disturbance={'amplitude': float(rng.uniform(0, 2)), 'omega': 0.2,
                                     'acts_on': ['output', 'measurement'][rng.integers(2)]},
                        actuator={'saturation': [11.1, 1000.0][rng.integers(2)], 'dead_zone': 0.5},
                        # the unmodelled dynamics on half the points, per wheel
                        servo={w: {'lag': float(rng.uniform(0, 0.06)) * (i % 2), 'delay': int(rng.integers(4))
                                   * (i % 2)} for w in ('left', 'right')}))
    return out


@pytest.mark.parametrize('seed', [1, 2])
def test_each_run_of_a_batch_is_the_single_run(base, seed):
    scenarios = random_points(base, 12, seed)
    batched = run_batch(scenarios)
    stopped = 0             # wheel-periods stopped by the stale-sample rule after a start
    for scn, got in zip(scenarios, batched, strict=True):
        want = run_offline(scn)
        assert len(got.t) == len(want.t) and got.goal_reached == want.goal_reached, scn.strategy
        stopped += int((~got.running[got.running.cumsum(axis=0) > 0]).sum())
        for field in FIELDS:
            np.testing.assert_array_equal(getattr(got, field), getattr(want, field),
                                          err_msg=f'{field} of {scn.strategy}, N = {scn.N}')
        for field in ('motor_energy', 'sensor_energy', 'time_saturated', 'time_dead_zone'):
            assert getattr(got, field) == getattr(want, field), field
    assert stopped > 0          # the points exercise the watchdog's stops and restarts


def test_runs_that_reach_the_goal_stop_there_and_the_rest_go_on(base):
    fast = base(strategy='mbdr', N=3, duration_limit=150.0)
    slow = base(strategy='mbdr', N=3, duration_limit=150.0, disturbance={'amplitude': 2.0, 'omega': 0.2})
    a, b = run_batch([fast, slow])
    assert a.goal_reached and len(a.t) == len(run_offline(fast).t) < 1500
    assert not b.goal_reached and len(b.t) == len(run_offline(slow).t) == 1500


def test_a_batch_refuses_runs_of_different_periods_or_paths(base):
    with pytest.raises(ValueError, match='shares the period'):
        run_batch([base(), base(T=0.05, controller={'kind': 'pid', 'Kp': 6, 'Ti': 0.12})])


def test_the_watchdog_figure_counts_what_the_stale_sample_rule_does(base):
    # an independent count from the samples the gate passed: a loop stops in each gap between samples that
    # outlasts its maximum age (the default, tied to N T), from the first period the age passes it to the next
    # sample, which restarts it on the slow grid
    N = 6
    scn = base(strategy='mbdr', N=N, duration_limit=60.0, seed=4,
               sensor={'kind': 'random', 'p_loss': 0.5, 'energy_per_sample': 3.9e-3, 'idle_power': 0.01})
    run = run_batch([scn])[0]
    max_age, K = default_max_age(N, scn.T), len(run.t)
    assert max_age == (LOST_IN_A_ROW + 1) * N * scn.T > MAX_SAMPLE_AGE
    samples = [int(k) for k in np.flatnonzero(run.sampled)] + [K]
    stops = stopped = 0
    for a, b in zip(samples, samples[1:], strict=False):
        late = [k for k in range(a + 1, b) if (k - a) * round(scn.T * 1e9) * 1e-9 > max_age]
        stops, stopped = stops + bool(late), stopped + len(late)
    assert stops > 0
    assert run.watchdog() == (2 * stops, stopped / (K - samples[0]))
    assert run.watchdog() == run_offline(scn).watchdog()
