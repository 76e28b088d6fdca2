# sensor_gate: the slow position sensor (every N-th fast period; N comes from common.yaml).
/**:   # not the node's name: rcl lets a named section beat -p, so `-p name:=value` would lose
  ros__parameters:
    pattern:
      kind: periodic          # periodic | random | bursts
      p_loss: 0.0
      burst_stay: 0.0
      seed: 0
    energy:
      per_sample: 0.0039      # J above idle per measurement (HC-SR04: 13 mA x 5 V x 60 ms)
      idle_power: 0.01        # W (HC-SR04: 2 mA x 5 V)
