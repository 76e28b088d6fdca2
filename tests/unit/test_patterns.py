import numpy as np
import pytest

from dr_ugv_control.patterns import MeasurementPattern


def test_periodic_pattern_is_eq1():
    mask = MeasurementPattern(N=3).mask(12)
    np.testing.assert_array_equal(np.flatnonzero(mask), [0, 3, 6, 9])


def test_random_losses_only_remove_scheduled_samples_at_the_loss_rate():
    p = MeasurementPattern(N=2, kind='random', p_loss=0.3, seed=4)
    mask = p.mask(40000)
    assert not mask[1::2].any()
    assert mask[::2].mean() == pytest.approx(0.7, abs=0.01)


def test_pattern_answers_the_same_whatever_the_order_of_questions():
    a = MeasurementPattern(N=3, kind='bursts', p_loss=0.2, burst_stay=0.6, seed=9)
    b = MeasurementPattern(N=3, kind='bursts', p_loss=0.2, burst_stay=0.6, seed=9)
    ks = list(range(300))
    backwards = [b.available(k) for k in reversed(ks)][::-1]
    np.testing.assert_array_equal(a.mask(300), backwards)


def test_burst_length_follows_the_gilbert_model():
    mask = MeasurementPattern(N=1, kind='bursts', p_loss=0.05, burst_stay=0.75, seed=1).mask(200000)
    lost = ~mask
    starts = np.flatnonzero(lost[1:] & ~lost[:-1]) + 1
    ends = np.flatnonzero(~lost[1:] & lost[:-1]) + 1
    ends = ends[ends > starts[0]][:len(starts) - 1]
    lengths = ends - starts[:len(ends)]
    assert lengths.mean() == pytest.approx(1 / (1 - 0.75), rel=0.05)


@pytest.mark.parametrize('kwargs, name', [({'N': 0}, 'N'), ({'N': 2.0}, 'N'), ({'kind': 'often'}, 'kind'),
                                          ({'p_loss': 1.0}, 'p_loss'), ({'burst_stay': -0.1}, 'burst_stay')])
def test_bad_pattern_parameters_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        MeasurementPattern(**kwargs)
