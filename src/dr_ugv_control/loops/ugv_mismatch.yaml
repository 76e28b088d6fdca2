# Paper sec. 7.2: the servo of eq. 12 controlled with a wrong model G_m(s) = 0.2/(0.2s + 1)
# (strong gain and time-constant uncertainty); PI of eq. 13 at T = 0.1 s, N = 3.
T: 0.1
N: 3
plant: {num: [0.1276], den: [0.1235, 1]}
model: {num: [0.2], den: [0.2, 1]}
controller: {kind: pid, Kp: 6, Ti: 0.12, Td: 0}
mbdr: {variant: model-matching}
