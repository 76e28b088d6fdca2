# wheel_controller: one per wheel (node names left_wheel_controller, right_wheel_controller: each drives the
# wheel its name begins with, or `-p wheel:=...`). /**, not node names: rcl lets a named section beat -p.
# The loop of sec. 7: plant eq. 12, PI of eq. 13 (Kp = 6, Ti = 0.12 s), N from common.yaml.
/**:
  ros__parameters:
    strategy: mbdr            # fast | ic | ic-realign | mbdr
    plant: {num: [0.1276], den: [0.1235, 1.0]}   # + dt: T for a discrete process (z; a delay)
    model: {num: [0.1276], den: [0.1235, 1.0]}   # the paper's mismatch: {num: [0.2], den: [0.2, 1.0]}
    pid: {Kp: 6.0, Ti: 0.12, Td: 0.0}
    mbdr: {variant: model-matching, resample: log}
