# Paper sec. 6, Example 2 with mismatch: real plant 0.13/(z^3 (z - 0.92)), model 0.15/(z - 0.9).
T: 1
N: 4
plant: {num: [0.13], den: [1, -0.92, 0, 0, 0], dt: 1}
model: {num: [0.15], den: [1, -0.9], dt: 1}
controller: {num: [3.5, -3], den: [1, -1], dt: 1}
mbdr: {variant: model-matching, resample: log}
