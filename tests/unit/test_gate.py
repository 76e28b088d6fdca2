"""The sensor gate against the measurement pattern, hand-counted energy, and rejection of bad inputs."""
import math

import pytest

from dr_ugv_control.patterns import MeasurementPattern
from dr_ugv_sim.gate import NONE, REJECTED_NONFINITE, REJECTED_ORDER, SAMPLE, GateParams, SensorGate

STATE = (1.0, 2.0, 0.3, 0.5, 0.6)  # x, y, yaw, w_left, w_right


def feed(gate: SensorGate, K: int, period: float = 0.1):
    return [gate.offer(k * period, STATE) for k in range(K)]


def test_periodic_gate_passes_every_nth_sample():
    gate = SensorGate(GateParams(N=3))
    decisions = feed(gate, 30)
    assert [d.k for d in decisions if d.passed] == list(range(0, 30, 3))
    assert all(d.status == (SAMPLE if d.k % 3 == 0 else NONE) for d in decisions)
    assert (gate.taken, gate.skipped, gate.lost) == (10, 20, 0)


@pytest.mark.parametrize('kind, p_loss, stay', [('random', 0.3, 0.0), ('bursts', 0.2, 0.6)])
def test_lossy_gate_follows_an_independent_pattern(kind, p_loss, stay):
    K = 600
    gate = SensorGate(GateParams(N=2, kind=kind, p_loss=p_loss, burst_stay=stay, seed=7))
    passed = [d.passed for d in feed(gate, K)]
    reference = MeasurementPattern(N=2, kind=kind, p_loss=p_loss, burst_stay=stay, seed=7).mask(K)
    assert passed == reference.tolist()
    assert gate.taken == reference.sum() and gate.skipped == K - reference.sum()
    assert gate.lost == K // 2 - reference.sum() > 0 and gate.triggered == K // 2


def test_sensor_energy_by_hand():
    gate = SensorGate(GateParams(N=3, energy_per_sample=0.004, idle_power=0.02))
    assert gate.energy == 0.0
    feed(gate, 31)  # t = 0 .. 3.0 s, samples at k = 0, 3, ..., 30: 11 of them
    assert gate.elapsed == pytest.approx(3.0)
    assert gate.energy == pytest.approx(0.02 * 3.0 + 11 * 0.004, abs=1e-15)


def test_lost_samples_cost_energy_too():
    params = GateParams(N=1, kind='random', p_loss=0.5, seed=3, energy_per_sample=1.0, idle_power=0.0)
    gate = SensorGate(params)
    feed(gate, 100)
    assert 0 < gate.lost < 100 and gate.energy == pytest.approx(100.0)


def test_default_energy_is_the_hc_sr04_assumption():
    gate = SensorGate(GateParams())  # N = 3, 3.9 mJ per sample, 10 mW idle
    feed(gate, 301)  # 30 s, 101 samples
    assert gate.energy == pytest.approx(0.01 * 30 + 101 * 3.9e-3)


@pytest.mark.parametrize('stamp, values', [
    (math.nan, STATE), (math.inf, STATE), (0.5, (math.nan, 0, 0, 0, 0)), (0.5, (0, 0, 0, 0, -math.inf)),
])
def test_nonfinite_inputs_are_rejected_and_counted(stamp, values):
    gate = SensorGate(GateParams(N=1))
    gate.offer(0.0, STATE)
    d = gate.offer(stamp, values)
    assert d.status == REJECTED_NONFINITE and d.k is None and not d.passed
    assert gate.rejected_nonfinite == 1 and (gate.taken, gate.skipped) == (1, 0)
    assert gate.offer(0.1, STATE).status == SAMPLE  # the bad input did not advance the order either


def test_out_of_order_inputs_are_rejected_and_counted():
    gate = SensorGate(GateParams(N=1))
    assert gate.offer(0.3, STATE).passed
    for stamp in (0.3, 0.2, 0.30001, -1.0):  # repeated, earlier, same period k = 3, negative
        d = gate.offer(stamp, STATE)
        assert d.status == REJECTED_ORDER and not d.passed
    assert gate.rejected_out_of_order == 4 and gate.taken == 1
    assert gate.offer(0.4, STATE).k == 4
    assert gate.elapsed == pytest.approx(0.1)


def test_rejected_inputs_do_not_consume_the_loss_draws():
    params = GateParams(N=1, kind='random', p_loss=0.4, seed=11)
    clean, noisy = SensorGate(params), SensorGate(params)
    expected = [d.passed for d in feed(clean, 50)]
    got = []
    for k in range(50):
        noisy.offer(k * 0.1, (math.nan,) * 5)
        got.append(noisy.offer(k * 0.1, STATE).passed)
        noisy.offer(k * 0.1 - 0.05, STATE)
    assert got == expected
    assert noisy.rejected_nonfinite == 50 and noisy.rejected_out_of_order == 50


def test_a_gap_in_the_inputs_keeps_the_schedule_on_the_stamp():
    gate = SensorGate(GateParams(N=3))
    assert [gate.offer(t, STATE).status for t in (0.0, 0.1, 0.5, 0.6)] == [SAMPLE, NONE, NONE, SAMPLE]


@pytest.mark.parametrize('kwargs, name', [
    ({'period': 0.0}, 'period'), ({'N': 0}, 'N'), ({'kind': 'sometimes'}, 'kind'),
    ({'p_loss': 1.0}, 'p_loss'),
    ({'energy_per_sample': -1e-3}, 'energy_per_sample'), ({'idle_power': math.nan}, 'idle_power'),
])
def test_invalid_parameters_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        GateParams(**kwargs)


def test_a_period_without_a_measurement_is_a_lost_sample_where_one_was_scheduled():
    """miss(): what a robot's gate calls for a slot its sensor delivered nothing in; a scheduled sample is
    lost (the sensor fired: its energy counted), any other period skipped, out of order refused."""
    g = SensorGate(GateParams(N=3))
    assert g.offer(0.0, (0.0,) * 9).passed
    assert not g.miss(0.1).passed and g.lost == 0 and g.skipped == 1
    assert not g.miss(0.3).passed and g.lost == 1 and g.triggered == 2
    assert g.miss(0.2).status == 'rejected_out_of_order'
    assert g.energy == pytest.approx(0.01 * 0.3 + 2 * 3.9e-3)


def test_the_pattern_counts_from_the_first_period_so_a_robots_clock_does_not_matter():
    """A robot's clock starts anywhere (1.7e9 s after the epoch): the loss draws of a random pattern are
    those of the same gate started at 0, shifted by the first period rounded down to the slow grid."""
    p = GateParams(N=3, kind='random', p_loss=0.4, seed=5)
    T, k0 = p.period, 17_000_000_001 - 17_000_000_001 % 3
    at_zero, at_epoch = SensorGate(p), SensorGate(p)
    for j in range(300):
        a = at_zero.offer(j * T, (0.0,) * 9).passed
        b = at_epoch.offer((k0 + j) * T, (0.0,) * 9).passed
        assert a == b and at_epoch.scheduled((k0 + j) * T) == (j % 3 == 0)
    assert at_zero.lost == at_epoch.lost > 0
