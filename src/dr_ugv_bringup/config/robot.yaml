# On a robot (no simulator): given after each node's own file (`ros2 launch dr_ugv_bringup h_path.launch.py
# sim:=false`, dr_ugv_bringup.stack(robot=True)). Set the names to your robot's: the joints of its
# joint_state_broadcaster, its forward command controllers, its position source.
/**:
  ros__parameters:
    use_sim_time: false
    # the managed nodes (gate, wheel controllers, bridge, planner) configure and activate themselves;
    # false: they wait for a lifecycle manager (nav2_lifecycle_manager with bond_timeout: 0.0)
    autostart: true
    # sensor_gate: sample the position source and /joint_states on the N T grid of the node clock
    source: robot
    pose_topic: /mocap/robot/pose       # a motion capture, UWB, a camera: geometry_msgs/PoseStamped
    pose_type: PoseStamped              # or Odometry
    max_lateness: 0.05                  # s: a period closed later than this has no sample
    left_wheel_names: [left_wheel_joint]      # diff_drive_controller's names (gate, odometry)
    right_wheel_names: [right_wheel_joint]
    # wheel controllers: one forward_command_controller per wheel, on the effort interface, in volts
    command_topic: /{wheel}_wheel_effort_controller/commands
    command_scale: 1.0                  # 1/11.1 for a duty-cycle interface on the 11.1 V battery
    # wheel_odometry: the robot's odom -> base_link, corrected by each position sample
    enable_odom_tf: true
    pose_correction: true
