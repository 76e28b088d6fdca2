"""The wheel loop's stale-sample rule (dr_ugv_control.supervisor), the same in the node and offline: against
the rule written out by hand for a sensor that goes silent and comes back."""
import math

import pytest

from dr_ugv_control.strategies import make_strategy
from dr_ugv_control.supervisor import LoopSupervisor
from dr_ugv_control.synthesis import design

T, N = 0.1, 3


@pytest.mark.parametrize('strategy', ['fast', 'ic', 'mbdr'])
def test_a_silent_sensor_stops_the_loop_and_it_restarts_on_the_slow_grid(ugv, strategy):
    controllers = design(ugv).controllers
    loop = LoopSupervisor(make_strategy(strategy, controllers), N, T, max_age=1.0)
    silent = range(12, 40)                       # no valid sample from k = 12 to 39
    ys = {k: 0.01 * k for k in range(80) if k % N == 0 and k not in silent}
    u = [loop.step(k, 1.0, ys.get(k), k % N == 0) for k in range(80)]
    # by hand: the last sample is k = 9; older than 1 s from k = 9 + 11 = 20 on; the first slow-grid
    # period with a fresh sample after that is k = 42 (40 is not a multiple of 3), where a reset strategy
    # starts again
    ref = make_strategy(strategy, controllers)
    expected = []
    for k in range(80):
        if 20 <= k < 42:
            expected.append(0.0)
            continue
        if k == 42:
            ref.reset()
        expected.append(ref.update(1.0, ys.get(k)))
    assert u == expected
    assert loop.counts['stale'] == 1 and loop.counts['restarts'] == 1
    assert loop.counts['stale_periods'] == 42 - 20
    assert loop.counts['samples_missing'] == sum(1 for k in range(80) if k % N == 0 and k in silent)


def test_never_stale_with_max_age_zero_and_the_stop_says_the_age(ugv):
    loop = LoopSupervisor(make_strategy('mbdr', design(ugv).controllers), N, T, max_age=0.0)
    assert all(math.isfinite(loop.step(k, 1.0, None, k % N == 0)) for k in range(50)) and loop.running
    loop = LoopSupervisor(make_strategy('mbdr', design(ugv).controllers), N, T, max_age=0.5)
    ages = []
    for k in range(10):
        loop.step(k, 1.0, 0.0 if k == 0 else None, k % N == 0)
        ages.append(loop.stopped_age)
    assert ages[6] == pytest.approx(0.6) and [a for a in ages if not math.isnan(a)] == [ages[6]]


@pytest.mark.parametrize('strategy', ['fast', 'ic', 'mbdr'])
def test_a_loop_does_not_start_before_its_first_sample(ugv, strategy):
    """A robot's sensor that is not there yet (the first five slow samples missing): 0 V until the first
    slow-grid period with a sample, k = 15, where the strategy starts as a fresh one does at k = 0; a loop
    without the rule (max_age 0) starts at once, blind (fast and IC then integrate r - 0; MBDR's G1 steps
    only on samples, so blind it gives 0 V anyway)."""
    controllers = design(ugv).controllers
    loop = LoopSupervisor(make_strategy(strategy, controllers), N, T)
    ys = {k: 0.02 * k for k in range(15, 60, N)}
    u = [loop.step(k, 1.0, ys.get(k), k % N == 0) for k in range(60)]
    ref = make_strategy(strategy, controllers)
    assert u == [0.0] * 15 + [ref.update(1.0, ys.get(k)) for k in range(15, 60)]
    assert loop.counts['restarts'] == 0 and loop.counts['stale'] == 0
    blind = LoopSupervisor(make_strategy(strategy, controllers), N, T, max_age=0.0)
    assert any(blind.step(k, 1.0, None, k % N == 0) != 0.0 for k in range(15)) == (strategy != 'mbdr')
