"""The dr-ugv node graph on a full ROS 2 install: `ros2 launch dr_ugv_bringup h_path.launch.py`.

The same nodes and installed parameter files that `dr-ugv scenario run` starts (one table,
dr_ugv_bringup.stack; there without `launch`, which is not available as pip wheels). Arguments, all
optional: strategy (fast | ic | ic-realign | mbdr), N, path_file (package://<pkg>/<file> or a path),
use_sim_time, lockstep, record (true: the dr-ugv recorder records the stack's topics into bag, with the
simulator in its lockstep loop), cmd_vel (true: cmd_vel_bridge instead of the planner, so that another
planner's /cmd_vel drives the wheel loops), sim (false: a robot, no simulator: config/robot.yaml after
each node's file, the wheel odometry's ~/odom on ``odom``; set the names in robot.yaml to your robot's),
autostart (false, with sim:=false or lockstep:=false: the managed nodes wait unconfigured, and
nav2_lifecycle_manager, which must be installed, brings them up in order: configure all, activate all;
``ros2 service call /lifecycle_manager_dr_ugv/manage_nodes nav2_msgs/srv/ManageLifecycleNodes`` pauses,
resumes, resets them).
For lockstep speed, start it as `dr-ugv scenario run` starts its nodes (docs/architecture.md); the node
processes inherit both: `FASTRTPS_DEFAULT_PROFILES_FILE=<the prefix of
dr_ugv_bringup>/share/dr_ugv_bringup/dds/fastdds_lockstep.xml chrt -b 0 ros2 launch dr_ugv_bringup
h_path.launch.py`.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from dr_ugv_bringup.stack import DEFAULT_PATH, FRONT_ENDS, MANAGED_EXECUTABLES, NODE_TABLE, ROBOT_INPUTS
from dr_ugv_ros.interfaces import graph_qos_overrides

RECORDER_WINDOW = 100   # as dr_ugv_experiments.runner: the simulator stays this close to the recorder


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument('strategy', default_value='mbdr', description='fast | ic | ic-realign | mbdr'),
        DeclareLaunchArgument('N', default_value='3', description='position sensor every N fast periods'),
        DeclareLaunchArgument('path_file', default_value=DEFAULT_PATH,
                              description='path YAML: package://<pkg>/<file> or a path'),
        DeclareLaunchArgument('use_sim_time', default_value='true'),
        DeclareLaunchArgument('lockstep', default_value='true', description='false: wall-clock pace'),
        DeclareLaunchArgument('record', default_value='false', description='true: record to bag'),
        DeclareLaunchArgument('bag', default_value='bags/launch', description='bag folder (must not exist)'),
        DeclareLaunchArgument('cmd_vel', default_value='false',
                              description='true: /cmd_vel drives the wheel loops (cmd_vel_bridge), no '
                                          'planner'),
        DeclareLaunchArgument('sim', default_value='true',
                              description='false: a robot (ros2_control, a position source), no simulator'),
        DeclareLaunchArgument('autostart', default_value='true',
                              description='false: nav2_lifecycle_manager configures and activates the '
                                          'managed nodes'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='every node and topic (but /clock) under this namespace'),
        OpaqueFunction(function=_graph),
    ])


def _graph(context) -> list[Node]:
    """The nodes, once the namespace is known: the QoS override parameters name the resolved topics."""
    arg = LaunchConfiguration
    namespace = arg('namespace').perform(context)
    config = PathJoinSubstitution([FindPackageShare('dr_ugv_bringup'), 'config'])
    record, cmd_vel = arg('record'), arg('cmd_vel')
    robot = arg('sim').perform(context) == 'false'
    with_planner = [n for n, *_ in NODE_TABLE if n != 'diff_drive_sim' and n not in FRONT_ENDS]
    with_bridge = [n for n in with_planner if n != 'pure_pursuit'] + list(FRONT_ENDS)
    overrides = {'use_sim_time': ParameterValue(arg('use_sim_time'), value_type=bool),
                 'N': ParameterValue(arg('N'), value_type=int)}
    if robot:       # the robot's clock, and its drivers' topics read as a foreign publisher offers them
        overrides['use_sim_time'] = False
    autostart = arg('autostart').perform(context) != 'false'
    if not autostart and not robot and arg('lockstep').perform(context) != 'false':
        raise RuntimeError('autostart:=false needs sim:=false or lockstep:=false: a lockstep simulator waits '
                           'for the answers to its period 0, which a node not yet active drops')
    managed = {n for n, _, executable, _ in NODE_TABLE if executable in MANAGED_EXECUTABLES}
    nodes = []
    for name, package, executable, params_file in NODE_TABLE:
        if robot and executable == 'diff_drive_sim':
            continue
        foreign = ROBOT_INPUTS if robot else frozenset()
        extra, condition = {**graph_qos_overrides(name, namespace, foreign), **overrides}, None
        if name in managed:
            extra['autostart'] = autostart
        if executable == 'wheel_controller':
            extra['wheel'] = name.split('_')[0]
            extra['strategy'] = arg('strategy')
            extra['reference_mode'] = PythonExpression(
                ['"latest" if "', cmd_vel, '" == "true" else "sampled"'])
        if executable == 'pure_pursuit':
            extra['path_file'] = arg('path_file')
            condition = UnlessCondition(cmd_vel)
        if name in FRONT_ENDS:
            condition = IfCondition(cmd_vel)
        if executable == 'diff_drive_sim':
            extra['lockstep'] = ParameterValue(arg('lockstep'), value_type=bool)
            extra['wait_for_nodes'] = ParameterValue(PythonExpression(
                [repr(with_bridge), ' if "', cmd_vel, '" == "true" else ', repr(with_planner)]),
                value_type=list[str])
            extra['recorder_window'] = ParameterValue(
                PythonExpression([f'{RECORDER_WINDOW} if "', record, '" == "true" else 0']), value_type=int)
        files = [PathJoinSubstitution([config, 'common.yaml']), PathJoinSubstitution([config, params_file])]
        nodes.append(Node(package=package, executable=executable, name=name, namespace=namespace,
                          output='screen',
                          condition=condition,
                          remappings=[('wheel_odometry/odom', 'odom')] if robot else [],
                          parameters=files + ([PathJoinSubstitution([config, 'robot.yaml'])] if robot else [])
                          + [extra]))
    recorder = Node(package='dr_ugv_bringup', executable='recorder', name='recorder', namespace=namespace,
                    output='screen',
                    condition=IfCondition(record),
                    parameters=[{'output': arg('bag'), 'use_sim_time': ParameterValue(arg('use_sim_time'),
                                                                                       value_type=bool)}])
    if not autostart:       # nav2_lifecycle_manager's parameters (lifecycle_manager.cpp); ours hold no bond
        names = [[n for n in started if n in managed] for started in (with_bridge, with_planner)]
        nodes.append(Node(
            package='nav2_lifecycle_manager', executable='lifecycle_manager', name='lifecycle_manager_dr_ugv',
            namespace=namespace, output='screen',
            parameters=[{'autostart': True, 'bond_timeout': 0.0, 'use_sim_time': overrides['use_sim_time'],
                         'node_names': ParameterValue(PythonExpression(
                             [repr(names[0]), ' if "', cmd_vel, '" == "true" else ', repr(names[1])]),
                             value_type=list[str])}]))
    return [*nodes, recorder]
