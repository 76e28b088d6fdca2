# diff_drive_sim: two eq. 12 servos (0.1276 / (0.1235 s + 1) rad/s per V) and the unicycle kinematics.
/**:   # not the node's name: rcl lets a named section beat -p, so `-p name:=value` would lose
  ros__parameters:
    lockstep: true            # step when both commands of the period are in; false: wall timer, ZOH
    wait_for_subscribers: 1   # before t_0: subscriptions on /odom and /wheel_encoders
    duration: 0.0             # s of simulated time, 0: run until stopped
    command_timeout: 0.5      # s, real time only: older commands give 0 V (0 disables)
    initial_pose: {x: 0.0, y: 0.0, yaw: 1.5707963267948966}   # start of the H path, heading +y
    disturbance: {amplitude: 0.0, omega: 0.2}                 # paper: d(t) = 2 sin(0.2 t) rad/s
    left:
      gain: 0.1276            # rad/s per V (eq. 12)
      tau: 0.1235             # s (eq. 12)
      saturation: 11.1        # V, 3-cell LiPo (sec. 7)
      dead_zone: 0.5          # V (assumption: the paper gives none)
      resistance: 2.2         # ohm (assumption: Pololu 37D 12 V stall current)
      back_emf: 0.0           # V s/rad, 0: 1/gain
      lag: 0.0                # s, an extra pole eq. 12 lacks (0: none; at most tau/2)
      delay: 0                # periods of transport delay of the command (0: none)
    right:
      gain: 0.1276
      tau: 0.1235
      saturation: 11.1
      dead_zone: 0.5
      resistance: 2.2
      back_emf: 0.0
      lag: 0.0
      delay: 0
