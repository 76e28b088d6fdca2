# Paper sec. 6, Example 1 with mismatch: the real plant is the model times (10s+1)/(100s+1).
T: 0.1
N: 3
plant: {num: [15, 1.5], den: [100, 201, 77, 0.75]}   # 1.5 (10s+1) / ((s+0.5)(s+1.5)(100s+1))
model: {num: [1.5], den: [1, 2, 0.75]}
controller: {kind: pid, Kp: 8, Ti: 3.2, Td: 0.2, Nd: .inf}   # the ideal derivative of [49]
mbdr: {variant: model-matching}
