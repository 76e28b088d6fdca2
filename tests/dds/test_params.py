"""dr_ugv_ros.params on a node in this process: runtime and read-only parameters."""
import pytest
import rclpy
from rclpy.parameter import Parameter

from dr_ugv_pursuit.pursuit import PursuitParams
from dr_ugv_ros.params import Params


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


def test_runtime_fields_are_writable_and_checked_the_others_read_only(make_node):
    node, p = make_node()
    params = p.dataclass(PursuitParams)
    seen = []
    p.on_set(lambda changes: seen.append(p.updated(params, changes)))
    assert node.set_parameters([Parameter('desired_linear_vel', value=0.02)])[0].successful
    assert seen[-1].desired_linear_vel == 0.02 and seen[-1].lookahead_dist == params.lookahead_dist
    refused = node.set_parameters([Parameter('desired_linear_vel', value=0.5)])[0]
    # 0.5 m/s is in the parameter's range, but not within the wheels' limit: the dataclass says so
    assert not refused.successful and refused.reason.startswith("parameter 'desired_linear_vel': ")
    assert 'wheel_speed_limit' in refused.reason and node.get_parameter('desired_linear_vel').value == 0.02
    assert not node.set_parameters([Parameter('wheel_separation', value=0.2)])[0].successful
    assert node.describe_parameter('desired_linear_vel').read_only is False
    assert node.describe_parameter('wheel_separation').read_only is True
