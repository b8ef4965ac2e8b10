format: myolattice-model
version: 1
name: linear_box
region: posterior
description: fuzz seed
degrees: [1, 1, 1]
size: [2, 2, 2]
control_points:
  - [0.0, 0.0, 0.0]
  - [0.03, 0.0, 0.0]
  - [0.0, 0.02, 0.0]
  - [0.03, 0.02, 0.0]
  - [0.0, 0.0, 0.1]
  - [0.03, 0.0, 0.1]
  - [0.0, 0.02, 0.1]
  - [0.03, 0.02, 0.1]
aponeuroses: ["U0", "U1"]
origin: U0
insertion: U1
