"""A bank of loops (the batched runner's) against the same loops stepped one by one as a node steps its one.

The strategies and the loop supervisor are one implementation for both (dr_ugv_control.masks); these tests
hold a bank's loops, each with its own controllers, samples, losses and masks, to the loops run alone, bit
for bit, and the one-loop path to plain Python numbers."""
import math

import numpy as np
import pytest

from dr_ugv_control.blocks import BlockBank, DiscreteBlock, DiscreteTF
from dr_ugv_control.loopfile import parse_loop
from dr_ugv_control.masks import measured, negate, select, some
from dr_ugv_control.strategies import STRATEGIES, make_bank, make_strategy
from dr_ugv_control.supervisor import LoopSupervisor
from dr_ugv_control.synthesis import design

from conftest import UGV

T = 0.1


def controllers(N: int, model_gain: float):
    return design(parse_loop({**UGV, 'N': N, 'model': {'num': [model_gain], 'den': [0.2, 1]}})).controllers


def test_a_block_bank_of_mixed_orders_is_its_blocks_one_by_one():
    tfs = [DiscreteTF((0.5,), (1.0, -0.9), T), DiscreteTF((1.0, 0.2), (1.0, -1.2, 0.4), T),
           DiscreteTF((2.0,), (1.0,), T), DiscreteTF((0.1, 0.0), (1.0, -0.5), T)]
    bank, alone = BlockBank(tfs), [DiscreteBlock(tf) for tf in tfs]
    rng = np.random.default_rng(1)
    for k in range(40):
        u, where = rng.normal(size=4), rng.random(4) < 0.7
        if k == 20:
            bank.reset(where)
            for b, w in zip(alone, where, strict=True):
                b.reset(w)
        y = bank.step(u, where)
        assert y.tolist() == [b.step(float(x), bool(w)) for b, x, w in zip(alone, u, where, strict=True)]


@pytest.mark.parametrize('name', STRATEGIES)
def test_a_strategy_bank_is_its_loops_one_by_one(name):
    cs = [controllers(N, g) for N, g in ((1, 0.2), (3, 0.15), (3, 0.25), (5, 0.2))]
    bank, alone = make_strategy(name, cs), [make_strategy(name, c) for c in cs]
    rng = np.random.default_rng(2)
    for k in range(60):
        r, y = rng.normal(size=4), rng.normal(size=4)
        y[rng.random(4) < 0.4] = np.nan                  # a bank's missing sample
        where = rng.random(4) < 0.8                       # the loops stepped now
        if k == 30:
            bank.reset(~where)
            for s, w in zip(alone, ~where, strict=True):
                s.reset(bool(w))
        u = bank.update(r, y, where)
        for i, s in enumerate(alone):
            if where[i]:
                assert u[i] == s.update(float(r[i]), None if math.isnan(y[i]) else float(y[i]))
        assert np.array_equal(bank.missing, [s.missing for s in alone])


def test_a_mixed_bank_under_the_supervisor_is_each_loop_supervised_alone():
    names = ['mbdr', 'fast', 'ic', 'mbdr', 'ic-realign', 'fast']
    cs = [controllers(N, 0.15) for N in (3, 1, 3, 2, 4, 3)]
    Ns = np.array([c.N for c in cs])
    bank = LoopSupervisor(make_bank(names, cs), Ns, T, max_age=0.35)
    alone = [LoopSupervisor(make_strategy(n, c), c.N, T, max_age=0.35)
             for n, c in zip(names, cs, strict=True)]
    rng = np.random.default_rng(3)
    for k in range(120):
        r, y = rng.normal(size=6), rng.normal(size=6)
        sampled = (k % Ns == 0) & (rng.random(6) < (0.2 if 40 <= k < 60 else 0.9))   # a stretch of losses
        u = bank.step(k, r, np.where(sampled, y, np.nan), sampled)
        assert u.tolist() == [s.step(k, float(r[i]), float(y[i]) if sampled[i] else None, bool(sampled[i]))
                              for i, s in enumerate(alone)]
    for key, count in bank.counts.items():
        # 'periods' is one count for the bank
        assert np.array_equal(np.broadcast_to(count, 6), [s.counts[key] for s in alone]), key
    assert sum(s.counts['stale'] for s in alone) > 0 and sum(s.counts['restarts'] for s in alone) > 0


def test_one_loop_stays_in_plain_python_numbers():
    assert type(select(True, 1.5, 2.0)) is float and select(False, None, 0.0) == 0.0
    assert negate(True) is False and some(np.bool_(True)) is True
    assert measured(None) is False and measured(0.3) is True and measured(math.nan) is False
    loop = LoopSupervisor(make_strategy('ic', controllers(3, 0.15)), 3, T)
    u = [loop.step(k, 1.0, 0.2 if k % 3 == 0 else None, k % 3 == 0) for k in range(9)]
    assert all(type(x) is float for x in u) and all(type(v) is int for v in loop.counts.values())


def test_a_nan_sample_is_a_missing_one_for_one_loop_too():
    c = controllers(3, 0.15)
    with_nan, with_none = make_strategy('ic', c), make_strategy('ic', c)
    for k in range(12):
        y = 0.1 * k if k % 3 == 0 else None
        assert with_nan.update(1.0, math.nan if y is None else y) == with_none.update(1.0, y)
