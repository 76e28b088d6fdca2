"""/tf made from /odom by the recorder: the bytes rosbags makes of the same transform."""
import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from dr_ugv_bag.odom_tf import TF_TYPE, tf_from_odometry

TS = get_typestore(Stores.ROS2_JAZZY)
M = TS.types


def odometry(frame: str, child: str, sec: int, nanosec: int, xyz, quat):
    P, Q, V = M['geometry_msgs/msg/Point'], M['geometry_msgs/msg/Quaternion'], M['geometry_msgs/msg/Vector3']
    pose = M['geometry_msgs/msg/Pose'](position=P(*xyz), orientation=Q(*quat))
    twist = M['geometry_msgs/msg/Twist'](linear=V(0.1, 0.0, 0.0), angular=V(0.0, 0.0, 0.2))
    return M['nav_msgs/msg/Odometry'](
        header=M['std_msgs/msg/Header'](stamp=M['builtin_interfaces/msg/Time'](sec, nanosec), frame_id=frame),
        child_frame_id=child,
        pose=M['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=np.arange(36, dtype=float)),
        twist=M['geometry_msgs/msg/TwistWithCovariance'](twist=twist, covariance=np.zeros(36)))


@pytest.mark.parametrize('frame, child', [('odom', 'base_link'), ('o', 'b'), ('odom_x', 'base_footprint'),
                                          ('od', 'base_link_long_name')])
def test_the_transform_is_the_odometry_pose_byte_for_byte(frame, child):
    odom = odometry(frame, child, 12, 300_000_000, (1.5, -0.25, 0.0), (0.0, 0.0, 0.6, 0.8))
    data = tf_from_odometry(TS.serialize_cdr(odom, 'nav_msgs/msg/Odometry'))
    p = odom.pose.pose
    expected = M[TF_TYPE](transforms=[M['geometry_msgs/msg/TransformStamped'](
        header=odom.header, child_frame_id=child, transform=M['geometry_msgs/msg/Transform'](
            translation=M['geometry_msgs/msg/Vector3'](p.position.x, p.position.y, p.position.z),
            rotation=p.orientation))])
    assert data == bytes(TS.serialize_cdr(expected, TF_TYPE))
    back = TS.deserialize_cdr(data, TF_TYPE).transforms[0]
    assert (back.header.frame_id, back.child_frame_id, back.transform.rotation.z) == (frame, child, 0.6)
