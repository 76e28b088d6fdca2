# Paper sec. 6, Example 2, second real plant: 0.4/(z^3 (z - 0.96)), model 0.15/(z - 0.9).
T: 1
N: 4
plant: {num: [0.4], den: [1, -0.96, 0, 0, 0], dt: 1}
model: {num: [0.15], den: [1, -0.9], dt: 1}
controller: {num: [3.5, -3], den: [1, -1], dt: 1}
mbdr: {variant: model-matching, resample: log}
