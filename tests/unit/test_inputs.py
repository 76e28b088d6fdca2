"""The period bookkeeping of every node (dr_ugv_ros.inputs), without DDS: each period once, in order;
rejections counted; a lost input detected from its topic's later periods."""
from collections import Counter

from dr_ugv_ros.inputs import PeriodInputs


def drain(inputs, needs=None):
    out = []
    while (period := inputs.take(needs)) is not None:
        out.append(period)
    return out


def test_a_period_waits_for_every_topic_then_comes_once_in_order():
    inputs = PeriodInputs(('odom', 'enc'))
    assert inputs.offer('enc', 0, 'e0') == 'new' and drain(inputs) == []       # 0 waits for its odom
    inputs.offer('odom', 0, 'o0')
    inputs.offer('odom', 1, 'o1')
    assert drain(inputs) == [(0, {'odom': 'o0', 'enc': 'e0'}, True)]            # 1 waits for its enc
    inputs.offer('enc', 1, 'e1')
    assert drain(inputs) == [(1, {'odom': 'o1', 'enc': 'e1'}, True)]


def test_rejections_are_counted_by_name():
    counts = Counter()
    inputs = PeriodInputs(('pose',), count=lambda name: counts.update([name]))
    for k in (3, 4):
        inputs.offer('pose', k, k)
        drain(inputs)
    assert [inputs.offer('pose', k, k) for k in (None, 2, 4, 5, 5)] == ['off_grid', 'old', 'repeat', 'new',
                                                                     'repeat']
    assert counts == {'rejected_off_grid': 1, 'rejected_out_of_order': 1, 'repeated': 2}


def test_a_lost_input_is_known_once_its_topic_delivered_a_later_period():
    inputs = PeriodInputs(('odom', 'enc'))
    inputs.offer('odom', 0, 'o0')
    inputs.offer('enc', 0, 'e0')
    inputs.offer('odom', 1, 'o1')            # enc of 1 not (yet) there: wait
    assert drain(inputs) == [(0, {'odom': 'o0', 'enc': 'e0'}, True)]
    inputs.offer('enc', 2, 'e2')             # enc moved past 1: it was lost
    inputs.offer('odom', 2, 'o2')
    assert drain(inputs) == [(1, {'odom': 'o1'}, False), (2, {'odom': 'o2', 'enc': 'e2'}, True)]


def test_what_a_period_needs_can_depend_on_its_inputs():
    # the wheel controller: the schedule first; a 'sample' period also its sample and reference
    def needs(k, have):
        return ('schedule',) if 'schedule' not in have else (('sample', 'ref') if have['schedule'] else ())
    inputs = PeriodInputs(('schedule', 'sample', 'ref'), leads=('schedule',))
    inputs.offer('ref', 0, 1.0)               # a reference before any schedule does not start the sequence
    assert drain(inputs, needs) == []
    inputs.offer('schedule', 0, True)
    assert drain(inputs, needs) == []         # waits for the sample
    inputs.offer('schedule', 1, False)
    inputs.offer('sample', 0, 0.5)
    assert drain(inputs, needs) == [(0, {'schedule': True, 'sample': 0.5, 'ref': 1.0}, True),
                                    (1, {'schedule': False}, True)]


def test_the_sequence_starts_at_start_and_a_lead_before_it_drops_the_older_inputs():
    inputs = PeriodInputs(('u',), start=5)
    assert inputs.offer('u', 4, 'x') == 'old'
    inputs.offer('u', 5, 'y')
    assert drain(inputs) == [(5, {'u': 'y'}, True)]
    inputs = PeriodInputs(('schedule', 'ref'), leads=('schedule',))
    inputs.offer('ref', 1, 'r1')
    inputs.offer('schedule', 3, 's3')
    assert drain(inputs, lambda k, have: ('schedule',)) == [(3, {'schedule': 's3'}, True)]
    assert inputs.buffers['ref'] == {}      # period 1's reference went with the start at 3


def test_take_latest_holds_the_newest_and_refuses_what_came_before():
    inputs = PeriodInputs(('u',))
    for k in (2, 7, 5):
        inputs.offer('u', k, k)
    assert inputs.take_latest() == (7, {'u': 7}) and inputs.offer('u', 6, 6) == 'old'
    assert inputs.take_latest() is None
