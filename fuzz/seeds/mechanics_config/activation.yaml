dt: 0.001
activation:
  tau_activation: 0.015
  tau_deactivation: 0.06
  smoothing_b: 0.1
  min_activation: 0.01
