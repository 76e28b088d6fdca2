"""The nodes beside the stack that the project did not write, each with the QoS and message type its own
source gives it (Jazzy). The edge tests put these on the far side, never the project's own table.

rclcpp's ``rclcpp::QoS(n)`` and rclpy's ``create_publisher(type, topic, n)`` are keep last n, reliable,
volatile (rmw_qos_profile_default); ``SensorDataQoS`` / ``qos_profile_sensor_data`` keep last 5, best effort,
volatile (rmw/qos_profiles.h).
"""
from __future__ import annotations

from dataclasses import dataclass

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)


def keep_last(depth: int, reliability=ReliabilityPolicy.RELIABLE) -> QoSProfile:
    """``rclcpp::QoS(depth)`` (reliable, volatile), or best effort where given."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class Neighbour:
    """A foreign endpoint: who, on which topic, which type, its QoS, and where that is written."""

    who: str
    topic: str
    type: str
    qos: QoSProfile
    source: str


# Publishers that feed the stack's inputs.
PUBLISHERS = (
    Neighbour('nav2 controller_server (Jazzy default: Twist)', '/cmd_vel', 'geometry_msgs/msg/Twist',
              keep_last(1), 'navigation2 jazzy nav2_controller/src/controller_server.cpp: '
              'TwistPublisher(node, "cmd_vel", 1); enable_stamped_cmd_vel false in Jazzy'),
    Neighbour('nav2 controller_server (enable_stamped_cmd_vel: true)', '/cmd_vel',
              'geometry_msgs/msg/TwistStamped', keep_last(1),
              'navigation2 nav2_util/include/nav2_util/twist_publisher.hpp'),
    Neighbour('teleop_twist_keyboard', '/cmd_vel', 'geometry_msgs/msg/Twist', keep_last(10),
              "teleop_twist_keyboard.py: node.create_publisher(TwistMsg, 'cmd_vel', 10); Twist unless "
              'stamped:=true'),
    Neighbour('teleop_twist_keyboard (stamped:=true)', '/cmd_vel', 'geometry_msgs/msg/TwistStamped',
              keep_last(10), "teleop_twist_keyboard.py: node.create_publisher(TwistMsg, 'cmd_vel', 10)"),
    Neighbour('nav2 planner_server', '/plan', 'nav_msgs/msg/Path', keep_last(1),
              'navigation2 jazzy nav2_planner/src/planner_server.cpp: '
              'create_publisher<nav_msgs::msg::Path>("plan", 1)'),
    Neighbour('a sensor driver (SensorDataQoS)', '/sensor/pose', 'geometry_msgs/msg/PoseStamped',
              qos_profile_sensor_data, 'rclpy.qos.qos_profile_sensor_data (rmw qos_profiles.h)'),
    Neighbour('a position driver (default QoS, depth 10)', '/sensor/pose', 'geometry_msgs/msg/PoseStamped',
              keep_last(10), 'rclpy create_publisher(type, topic, 10)'),
    Neighbour('a wheel-speed driver (SensorDataQoS)', '/sensor/wheel_speeds', 'sensor_msgs/msg/JointState',
              qos_profile_sensor_data, 'rclpy.qos.qos_profile_sensor_data'),
    Neighbour('joint_state_broadcaster (SystemDefaultsQoS: Fast DDS writer defaults, reliable, volatile)',
              '/sensor/wheel_speeds', 'sensor_msgs/msg/JointState', keep_last(1),
              'ros2_controllers jazzy joint_state_broadcaster/src/joint_state_broadcaster.cpp: '
              'create_publisher<JointState>("joint_states", rclcpp::SystemDefaultsQoS())'),
    Neighbour('an odometry driver (SensorDataQoS)', '/odom', 'nav_msgs/msg/Odometry', qos_profile_sensor_data,
              'rclpy.qos.qos_profile_sensor_data'),
    Neighbour('an encoder driver (default QoS, depth 10)', '/wheel_encoders', 'sensor_msgs/msg/JointState',
              keep_last(10), 'rclpy create_publisher(type, topic, 10)'),
    Neighbour('a schedule from a sensor driver (SensorDataQoS)', '/sensor/schedule',
              'sensor_msgs/msg/TimeReference', qos_profile_sensor_data, 'rclpy.qos.qos_profile_sensor_data'),
    Neighbour('another planner (default QoS, depth 10)', '/wheel_speed_ref', 'sensor_msgs/msg/JointState',
              keep_last(10), 'rclpy create_publisher(type, topic, 10)'),
    Neighbour('a motor driver harness (default QoS, depth 10)', '/left/voltage_cmd',
              'dr_ugv_msgs/msg/WheelCommand', keep_last(10), 'rclpy create_publisher(type, topic, 10)'),
)

# Subscribers that read what the stack publishes (any topic).
SUBSCRIBERS = (
    Neighbour('rviz2 display', '*', '*', keep_last(5),
              'rviz_common/include/rviz_common/ros_topic_display.hpp: qos_profile(5)'),
    Neighbour('ros2 topic echo (no publisher agreement: reliable, volatile, depth 10)', '*', '*',
              keep_last(10),
              'ros2cli ros2topic/api/__init__.py: choose_qos'),
    Neighbour('ros2 topic echo --qos-reliability best_effort', '*', '*',
              keep_last(10, ReliabilityPolicy.BEST_EFFORT), 'ros2cli ros2topic/verb/echo.py'),
    Neighbour('a plotting tool (SensorDataQoS)', '*', '*', qos_profile_sensor_data,
              'rclpy.qos.qos_profile_sensor_data'),
)


class ForeignNode:
    """A plain rclpy node on the test's domain, spun by rclpy's own executor in a thread, as any ROS node the
    project did not write: its endpoints are made with the neighbour's QoS, never the project's table."""

    def __init__(self, name: str):
        import threading

        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from dr_ugv_experiments.graph import domain_id
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id(),
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.received: dict[str, list] = {}
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException
        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass

    def listen(self, topic: str, msg_type: type, qos: QoSProfile, key: str = ''):
        """Keep every message of ``topic`` in ``received[key or topic]``; the subscription."""
        key = key or topic
        self.received.setdefault(key, [])

        def keep(msg, key=key):
            with self.lock:
                self.received[key].append(msg)
        return self.node.create_subscription(msg_type, topic, keep, qos)

    def get(self, topic: str) -> list:
        with self.lock:
            return list(self.received[topic])

    def close(self) -> None:
        import rclpy
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)

    def __enter__(self) -> ForeignNode:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
