"""dr_ugv_ros.params on a node in this process: runtime and read-only parameters, former names."""
import pytest
import rclpy
from rclpy.parameter import Parameter

from dr_ugv_pursuit.pursuit import PursuitParams
from dr_ugv_ros.params import ConfigError, Params


@pytest.fixture
def make_node():
    context = rclpy.Context()
    rclpy.init(context=context)
    nodes = []

    def make(**overrides):
        node = rclpy.create_node(f'planner_under_test_{len(nodes)}', context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        nodes.append(node)
        return node, Params(node)
    yield make
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_a_former_name_is_read_and_a_conflict_is_refused(make_node):
    node, p = make_node(lookahead=0.3, speed=0.025)
    params = p.dataclass(PursuitParams)
    assert (params.lookahead, params.speed) == (0.3, 0.025)
    assert node.get_parameter('lookahead_dist').value == 0.3
    _, p = make_node(lookahead=0.3, lookahead_dist=0.2)
    with pytest.raises(ConfigError, match=r"parameter 'lookahead': the former name of 'lookahead_dist'"):
        p.dataclass(PursuitParams)


def test_runtime_fields_are_writable_and_checked_the_others_read_only(make_node):
    node, p = make_node()
    params = p.dataclass(PursuitParams)
    seen = []
    p.on_set(lambda changes: seen.append(p.updated(params, changes)))
    assert node.set_parameters([Parameter('desired_linear_vel', value=0.02)])[0].successful
    assert seen[-1].speed == 0.02 and seen[-1].lookahead == params.lookahead
    refused = node.set_parameters([Parameter('desired_linear_vel', value=0.5)])[0]
    # 0.5 m/s is in the parameter's range, but not within the wheels' limit: the dataclass says so
    assert not refused.successful and refused.reason.startswith("parameter 'desired_linear_vel': ")
    assert 'wheel_speed_limit' in refused.reason and node.get_parameter('desired_linear_vel').value == 0.02
    assert not node.set_parameters([Parameter('wheel_separation', value=0.2)])[0].successful
    assert node.describe_parameter('desired_linear_vel').read_only is False
    assert node.describe_parameter('wheel_separation').read_only is True
