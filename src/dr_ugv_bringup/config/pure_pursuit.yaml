# pure_pursuit: pure pursuit on the position samples (dr_ugv_pursuit.pursuit defaults; names as Nav2 RPP's
# where the meaning is the same; all but path_file may be set while the node runs).
/**:   # not the node's name: rcl lets a named section beat -p, so `-p name:=value` would lose
  ros__parameters:
    path_file: package://dr_ugv_pursuit/paths/h_path.yaml   # installed; a plain path: from the working dir
    max_pose_age: 0.5         # s by the node clock; older poses stop the robot (0 disables)
    lookahead_dist: 0.15
    desired_linear_vel: 0.03
    wheel_speed_limit: 1.2
    search_window: 0.3
    cusp_tolerance: 0.03
    goal_tolerance: 0.02
    approach_velocity_scaling_dist: 0.1
    min_approach_linear_velocity: 0.01
    rotate_enter_angle: 1.0
    rotate_exit_angle: 0.15
    rotate_to_heading_angular_vel: 0.4
    rotate_gain: 1.0
