"""Every edge of the interface table against the QoS its real neighbours offer and request (neighbours.py),
checked by rmw's own rule (rclpy.qos.qos_check_compatible); no DDS traffic."""
import pytest
from neighbours import PUBLISHERS, SUBSCRIBERS
from rclpy.qos import QoSCompatibility, qos_check_compatible

from dr_ugv_bringup.stack import NODES, stack
from dr_ugv_ros.interfaces import BY_NAME, OUTSIDE, TOPICS, graph_qos_overrides, subscription_profile
from dr_ugv_ros.qos import PROFILES, profile


def compatible(pub, sub) -> bool:
    return qos_check_compatible(pub, sub)[0] != QoSCompatibility.ERROR


@pytest.mark.parametrize('neighbour', PUBLISHERS, ids=lambda n: f'{n.topic} from {n.who}')
def test_every_input_takes_what_its_foreign_publishers_offer(neighbour):
    t = BY_NAME[neighbour.topic]
    assert t.inlet, f'{t.name} is fed from outside ({neighbour.who}) but has no inlet profile'
    assert compatible(neighbour.qos, PROFILES[subscription_profile(t.name)]), neighbour.source
    if neighbour.type != t.type:     # /cmd_vel as Twist: the bridge's enable_stamped_cmd_vel false
        assert (t.name, neighbour.type) == ('/cmd_vel', 'geometry_msgs/msg/Twist')


@pytest.mark.parametrize('neighbour', SUBSCRIBERS, ids=lambda n: n.who)
def test_every_published_topic_reaches_the_tools_that_read_it(neighbour):
    assert [t.name for t in TOPICS if not compatible(PROFILES[t.qos], neighbour.qos)] == []


def test_the_subscriptions_of_the_stack_before_matched_neither_nav2_nor_teleop():
    """The check bites: a transient-local reader (the profile every input had) refuses a volatile writer."""
    nav2 = next(n for n in PUBLISHERS if n.topic == '/cmd_vel')
    assert not compatible(nav2.qos, PROFILES['stream'])
    assert not compatible(next(n for n in PUBLISHERS if n.topic == '/plan').qos, PROFILES['latest'])


def test_inside_a_graph_each_input_fed_only_by_the_stack_takes_its_publishers_whole_history():
    """The lockstep guarantee: every subscription whose publishers all run in the graph requests what they
    offer (transient local, reliable, their depth), so a reader that matched first still gets period 0;
    inputs that outside nodes feed keep the foreign-friendly profile."""
    for spec in stack(nodes=NODES):
        subscribed = [t for t in TOPICS if spec.name in t.subscribers and t.inlet]
        for t in subscribed:
            keys = {k: v for k, v in spec.overrides.items() if k.startswith(f'qos_overrides.{t.name}.')}
            if OUTSIDE in t.publishers:
                assert keys == {}, t.name
                continue
            policies = {k.rsplit('.', 1)[1]: v for k, v in keys.items()}
            got = profile({**{'history': 'keep_last'}, **policies})
            offered = PROFILES[t.qos]
            assert (got.durability, got.reliability, got.depth) == \
                (offered.durability, offered.reliability, offered.depth), t.name
            assert compatible(offered, got)


def test_the_overrides_follow_the_namespace():
    plain, spaced = graph_qos_overrides('sensor_gate'), graph_qos_overrides('sensor_gate', '/robot1')
    assert sorted(k.replace('/robot1', '', 1) for k in spaced) == sorted(plain)
    assert all(k.startswith('qos_overrides./robot1/') for k in spaced)
