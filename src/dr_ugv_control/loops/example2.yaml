# Paper sec. 6, Example 2 (from [30]), no mismatch: G_pmodel(z) = 0.15/(z - 0.9) at T = 1,
# PI G_R(z) = 3 + 0.5/(1 - z^-1) = (3.5z - 3)/(z - 1), N = 4. M^{NT} by resampling M^T (log).
T: 1
N: 4
plant: {num: [0.15], den: [1, -0.9], dt: 1}
controller: {num: [3.5, -3], den: [1, -1], dt: 1}
mbdr: {variant: model-matching, resample: log}
