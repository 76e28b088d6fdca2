"""The paper's UGV wheel servo (sec. 7, eq. 12): G(s) = K / (tau s + 1), one definition for the simulated
servo's defaults and the wheel controller's default plant and model. No ROS import."""

GAIN = 0.1276        # K, rad/s per V (eq. 12)
TAU = 0.1235         # tau, s (eq. 12)
EQ12 = {'num': [GAIN], 'den': [TAU, 1.0]}
