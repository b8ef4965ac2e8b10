# A unipennate muscle (soleus-like compartment, scaled down) for `myolattice make`.
# Format: docs/spec-format.md. SI metres, angles in degrees.
format: myolattice-spec
version: 1
name: unipennate
description: unipennate block with pennation and fibre-length gradients, curved aponeuroses
architecture: unipennate
aponeurosis:
  length: 0.060              # deep (origin) aponeurosis along the muscle (m)
  width: [0.030, 0.024]      # muscle width at its proximal and distal end (m)
belly:
  thickness_across: [0.85, 1.15]  # relative thickness at the two side edges (linear across)
fibres:
  length: [0.045, 0.035]     # fibre length at mid-width, proximal -> distal (m)
  pennation_deg: [20, 30]    # fibre angle to the deep aponeurosis, proximal -> distal
curvature:
  deep_sag: 0.0015           # the deep aponeurosis sags 1.5 mm across the width
  superficial_sag: 0.001     # the superficial aponeurosis bulges 1 mm at mid-chord
attachments:
  origin: {face: U0, v: [0.0, 0.5], w: [0.0, 1.0]}   # proximal half of the deep aponeurosis on bone
  insertion: {tendon_edge: V1}                       # the tendon leaves the superficial aponeurosis' distal edge
digitise: {layers: 6, fibres: 8, points: 9, noise: 0.0, seed: 1}
fit: {lattice: [6, 6, 6], degree: 3}
