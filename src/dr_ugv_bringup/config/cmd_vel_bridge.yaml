# cmd_vel_bridge: /cmd_vel (any planner) -> /wheel_speed_ref for the dual-rate wheel loops
# (dr_ugv_control.cmd_vel; names as diff_drive_controller's). The wheel controllers then need
# reference_mode: latest. Not part of the scenario graph: started by hand or by the launch file's cmd_vel:=true.
/**:   # not the node's name: rcl lets a named section beat -p, so `-p name:=value` would lose
  ros__parameters:
    enable_stamped_cmd_vel: true   # false: geometry_msgs/Twist (Nav2's enable_stamped_cmd_vel)
    wheel_radius: 0.035
    wheel_separation: 0.15
    cmd_vel_timeout: 0.5           # s without a command: zero references (may be set while running)
    wheel_speed_limit: 1.2         # rad/s, both wheels scaled by one factor (may be set while running)
