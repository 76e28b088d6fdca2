# The paper's UGV experiment (sec. 7, Figs. 23-24): pure pursuit on the H path, per-wheel
# dual-rate wheel-speed loops, the position sensor read every N fast periods.
# `dr-ugv scenario run` runs the top-level settings; `dr-ugv scenario compare` runs the grid below.
name: h_path
T: 0.1                      # fast (control) period, s (eq. 13)
N: 3                        # the sensor is read every N*T (paper: T0 = 0.3 s)
strategy: mbdr              # fast | ic | ic-realign | mbdr
path: package://dr_ugv_pursuit/paths/h_path.yaml  # installed; a plain path: relative to this file
duration_limit: 400.0       # simulated seconds before the run is stopped
seed: 0                     # sensor losses

robot: {wheel_radius: 0.035, wheel_separation: 0.15}   # m (assumed: the paper gives none)
servo:                      # the real wheel servos, eq. 12 (rad/s per V, s)
  left: {gain: 0.1276, tau: 0.1235}
  right: {gain: 0.1276, tau: 0.1235}   # + lag (s), delay (periods): an extra pole, a transport delay
actuator: {saturation: 11.1, dead_zone: 0.5}           # V: 3-cell battery; assumed dead zone

model: {num: [0.2], den: [0.2, 1]}       # the designer's model: the paper's mismatch (sec. 7)
controller: {kind: pid, Kp: 6, Ti: 0.12}               # the PI of sec. 7 (eq. 13 at T)
mbdr: {variant: model-matching}

disturbance: {amplitude: 0.0, omega: 0.2, acts_on: output}  # d(t) = A sin(omega t) rad/s on the wheel
                                                           # speed (acts_on: measurement: a sensor error)
sensor: {kind: periodic, p_loss: 0.0, burst_stay: 0.0, energy_per_sample: 3.9e-3, idle_power: 0.01}
pursuit: {desired_linear_vel: 0.03, lookahead_dist: 0.15}   # m/s, m (Nav2 RPP's names)

compare:                    # strategies x N x cases
  strategies: [fast, ic, mbdr]
  N: [1, 3]
  cases:
    mismatch: {}
    # The paper's d(t) = 2 sin(0.2 t) (sec. 7.2) is larger than the 1.42 rad/s the servo can reach at
    # 11.1 V (0.1276 rad/s per V): no strategy can reject it. A disturbance the wheels can reject:
    mismatch+disturbance-0.3: {disturbance: {amplitude: 0.3, omega: 0.2}}
    mismatch+disturbance: {disturbance: {amplitude: 2.0, omega: 0.2}}
