# Paper sec. 6, Example 1, no mismatch: G_pmodel = 1.5/((s+0.5)(s+1.5)), serial PID Kp = 8,
# Td = 0.2, Ti = 3.2 discretized by [49] at T = 0.1 s, output measured every N T = 0.3 s.
T: 0.1
N: 3
plant: {num: [1.5], den: [1, 2, 0.75]}
controller: {kind: pid, Kp: 8, Ti: 3.2, Td: 0.2, Nd: .inf}   # the ideal derivative of [49]
mbdr: {variant: model-matching}
