# The paper's Example 2 on the UGV: a real servo with dynamics its first-order model lacks, where the paper
# finds IC better than MBDR. `dr-ugv study package://dr_ugv_bringup/studies/unmodelled.yaml`.
# A grid: the real servos get a transport delay of 0-5 fast periods and an extra pole in front of eq. 12
# (time constant 0, 0.25 or 0.5 of tau); the model is the rest of the servo, exact; no losses, no
# disturbance, the battery's saturation kept. Each cell is run with IC and MBDR at N = 2 and at N = 4
# (Example 2's), and with the fast loop at N = 1; the report's map places the paper's Examples 1 and 2.
name: unmodelled
scenario: package://dr_ugv_bringup/scenarios/h_path.yaml
sampling: grid
strategies: [ic, mbdr]
reference: fast
axes:
  delay: [0, 1, 2, 3, 4, 5]
  lag_ratio: [0.0, 0.25, 0.5]
  N: [2, 4]
