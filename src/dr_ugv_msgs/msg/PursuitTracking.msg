# The planner's feedback for one position sample (dr_ugv_pursuit.pursuit).
uint8 TRACK=0             # following the path
uint8 ROTATE=1            # turning on the spot towards the carrot (a cusp, a large heading error)
uint8 GOAL=2              # at the goal: zero wheel speeds

std_msgs/Header header    # stamp: the sample's t_k; frame_id: the path's frame
float64 cross_track_error # m, + when the robot is left of the path
float64 heading_error     # rad, the path's heading minus the robot's, wrapped to [-pi, pi), + = turn left
float64 progress          # m along the path
float64 remaining_length  # m of path left
float64 linear_velocity   # v, the body speed commanded, m/s
float64 angular_velocity  # omega, the body turn rate commanded, rad/s
uint32 path_index         # the path segment followed
uint8 mode                # TRACK, ROTATE or GOAL
bool goal_reached
