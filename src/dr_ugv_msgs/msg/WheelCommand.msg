# A wheel's command for one fast period: the armature voltage u(k), applied from t_k to t_k + T.
std_msgs/Header header    # stamp: t_k, the period's time; frame_id: the wheel's joint
float64 voltage           # V
