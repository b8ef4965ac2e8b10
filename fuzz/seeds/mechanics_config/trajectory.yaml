dt: 0.0005
activation:
  tau_activation: 0.01
  max_substep: 0.0005
insertion:
  trajectory: [[0.0, 0.0], [0.5, -0.005], [1.0, 0.002]]
groups:
  - {name: deep, v: [0, 0.5], w: [0, 1]}
  - {name: superficial, v: [0.5, 1], w: [0, 1]}
