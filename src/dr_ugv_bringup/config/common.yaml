# Shared by every node of the dr-ugv stack; pass it first (later --params-file and -p override it).
# A node ignores the keys it does not declare.
/**:
  ros__parameters:
    period: 0.1               # fast (control) period T, s (eq. 13)
    N: 3                      # position sensor every N T: T0 = 0.3 s (sec. 7.2)
    wheel_radius: 0.035       # m, simulator and planner must agree
    wheel_separation: 0.15    # m
    diagnostics_period: 1.0   # /diagnostics every 1 s of stamps
