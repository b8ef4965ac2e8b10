# A multipennate muscle (deltoid-like): four pennate compartments, two bipennate pairs side
# by side across the width, each pair on its own central aponeurosis.
format: myolattice-spec
version: 1
name: multipennate
architecture: multipennate
compartments: 4
aponeurosis:
  length: 0.05
  width: [0.040, 0.032]
fibres:
  length: [0.030, 0.036]
  pennation_deg: [28, 18]
curvature:
  superficial_sag: 0.0015
digitise: {layers: 5, fibres: 7, points: 8}
fit: {lattice: [5, 5, 5], degree: 3}
