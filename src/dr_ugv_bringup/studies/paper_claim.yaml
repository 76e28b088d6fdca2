# The paper's conclusion as a map: "MBDR outperforms IC when there are measurement losses, disturbances
# and the model of the process contains uncertainties". `dr-ugv study` (this file is its default).
# A factorial design: each of the three conditions on or off, in all 8 combinations (the nominal draws,
# none of them, included), with random levels where on. Each draw is run with IC and MBDR, and with the
# fast loop at N = 1 as the yardstick, on the H path of the default scenario; the report adds the points
# of its two questions (d = 2 sin(0.2 t) without saturation; the paper's 27 % power cut).
name: paper_claim
scenario: package://dr_ugv_bringup/scenarios/h_path.yaml
sampling: factorial
factors: [losses, disturbance, model_error]
samples: 19                     # draws per combination: 152 draws x 3 runs, about 25 s on 2 cores
seed: 1
strategies: [ic, mbdr]
reference: fast
axes:                           # the ranges where a condition is on (off: no loss, no disturbance, the
  gain_ratio: [0.5, 2.0]        #   model equal to the real servo); model gain / the real servo's
  tau_ratio: [0.5, 2.0]         # model time constant / the real servo's (log-uniform)
  N: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
  loss: [0.05, 0.5]             # probability that a scheduled sample is lost (uniform)
  disturbance: [0.1, 2.0]       # d(t) = A sin(0.2 t) rad/s on the wheel speed (uniform A)
  disturbance_omega: [0.2]
  saturation: [true, false]     # false: the battery's 11.1 V lifted (the linear regime)
  seed: [0, 1, 2]               # of the losses
