"""The dr-ugv node graph on a full ROS 2 install: `ros2 launch dr_ugv_bringup h_path.launch.py`.

The same five nodes and parameter files that `dr-ugv scenario run` starts (there without `launch`,
which is not available as pip wheels). Arguments: strategy (fast | ic | ic-realign | mbdr), N,
params_dir (the workspace's ros2_ws/params), path_file, use_sim_time, lockstep. Record with
`ros2 bag record -s mcap --use-sim-time -a`, or the dr-ugv recorder node. For lockstep speed, start it as
`dr-ugv scenario run` starts its nodes (docs/architecture.md); the node processes inherit both:
`FASTRTPS_DEFAULT_PROFILES_FILE=ros2_ws/dds/fastdds_lockstep.xml chrt -b 0 ros2 launch dr_ugv_bringup …`.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

NODES = [  # (package, executable, node name, params file)
    ('dr_ugv_sim', 'diff_drive_sim', 'diff_drive_sim', 'diff_drive_sim.yaml'),
    ('dr_ugv_sim', 'sensor_gate', 'sensor_gate', 'sensor_gate.yaml'),
    ('dr_ugv_pursuit', 'pure_pursuit', 'pure_pursuit', 'pure_pursuit.yaml'),
    ('dr_ugv_control', 'wheel_controller', 'left_wheel_controller', 'wheel_controller.yaml'),
    ('dr_ugv_control', 'wheel_controller', 'right_wheel_controller', 'wheel_controller.yaml'),
]


def generate_launch_description() -> LaunchDescription:
    arg = LaunchConfiguration
    params = arg('params_dir')
    overrides = {'use_sim_time': ParameterValue(arg('use_sim_time'), value_type=bool),
                 'N': ParameterValue(arg('N'), value_type=int)}
    nodes = []
    for package, executable, name, params_file in NODES:
        extra = dict(overrides)
        if executable == 'wheel_controller':
            extra['strategy'] = arg('strategy')
        if executable == 'pure_pursuit':
            extra['path_file'] = arg('path_file')
        if executable == 'diff_drive_sim':
            extra['lockstep'] = ParameterValue(arg('lockstep'), value_type=bool)
            extra['wait_for_nodes'] = [n for _, _, n, _ in NODES if n != 'diff_drive_sim']
        nodes.append(Node(package=package, executable=executable, name=name, output='screen',
                          parameters=[PathJoinSubstitution([params, 'common.yaml']),
                                      PathJoinSubstitution([params, params_file]), extra]))
    return LaunchDescription([
        DeclareLaunchArgument('strategy', default_value='mbdr', description='fast | ic | ic-realign | mbdr'),
        DeclareLaunchArgument('N', default_value='3', description='position sensor every N fast periods'),
        DeclareLaunchArgument('params_dir', description='the ros2_ws/params folder of the workspace'),
        DeclareLaunchArgument('path_file', description='path YAML, e.g. ros2_ws/paths/h_path.yaml'),
        DeclareLaunchArgument('use_sim_time', default_value='true'),
        DeclareLaunchArgument('lockstep', default_value='true', description='false: wall-clock pace'),
        *nodes,
    ])
