# The UGV wheel-speed loop of the paper (sec. 7): servo eq. 12, PI of eq. 13, N = 3.
T: 0.1
N: 3
plant: {num: [0.1276], den: [0.1235, 1]}   # W(s)/V(s), rad/s per V (eq. 12)
controller: {kind: pid, Kp: 6, Ti: 0.12, Td: 0}
mbdr: {variant: model-matching}
