# A wheel controller's signals in one fast period (dr_ugv_control.strategies); NaN where the strategy has none.
std_msgs/Header header    # stamp: t_k; frame_id: the wheel's joint
float64 reference         # r(k), the wheel-speed reference held, rad/s
float64 measurement       # y(k), the wheel-speed sample of this period (NaN when none came), rad/s
float64 command           # u(k), V (as on voltage_cmd)
bool running              # false while the stale-sample watchdog holds the loop at 0 V
float64 output_used       # fast, IC: the output the controller used (the sample, the held sample, the model's), rad/s
float64 model_output      # IC: the model's output, rad/s
float64 error             # fast, IC: e(k) = r(k) - output_used, rad/s
float64 slow_output       # MBDR: v, the slow controller G1's output, held over N periods into G2
