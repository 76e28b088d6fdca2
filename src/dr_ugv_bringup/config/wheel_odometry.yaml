# wheel_odometry: diff_drive_controller's odometry from /joint_states (its parameter names; wheel_radius and
# wheel_separation come from common.yaml). These are the simulation graph's settings: the simulator's ground
# truth owns odom -> base_link, so no /tf and no correction (the bag report gives the odometry's drift). On a
# robot: enable_odom_tf: true, pose_correction: true, and remap ~/odom to odom (config/robot.yaml).
/**:
  ros__parameters:
    left_wheel_names: [left_wheel_joint]
    right_wheel_names: [right_wheel_joint]
    odom_frame_id: odom
    base_frame_id: base_link
    position_feedback: true
    velocity_rolling_window_size: 10
    pose_covariance_diagonal: [0.001, 0.001, 0.0, 0.0, 0.0, 0.01]    # m^2, rad^2 (assumed)
    twist_covariance_diagonal: [0.001, 0.0, 0.0, 0.0, 0.0, 0.01]
    enable_odom_tf: false
    pose_correction: false
