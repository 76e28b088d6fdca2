# pure_pursuit: pure pursuit on the position samples (dr_ugv_pursuit.pursuit defaults).
pure_pursuit:
  ros__parameters:
    path_file: package://dr_ugv_pursuit/paths/h_path.yaml   # installed; a plain path: from the working dir
    max_pose_age: 0.5         # s by the node clock; older poses stop the robot (0 disables)
    lookahead: 0.15
    speed: 0.03
    wheel_speed_limit: 1.2
    search_window: 0.3
    cusp_tolerance: 0.03
    goal_tolerance: 0.02
    approach_distance: 0.1
    min_approach_speed: 0.01
    rotate_enter_angle: 1.0
    rotate_exit_angle: 0.15
    rotate_speed: 0.4
    rotate_gain: 1.0
