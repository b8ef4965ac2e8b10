# A bipennate muscle (rectus-femoris-like): two mirrored halves on one central aponeurosis.
format: myolattice-spec
version: 1
name: bipennate
architecture: bipennate
belly:
  length: 0.095              # belly length along the muscle (m); the aponeurosis length follows
aponeurosis:
  width: [0.028]             # constant width (m)
fibres:
  length: [0.040, 0.050]
  pennation_deg: [15, 25]
curvature:
  deep_sag: 0.001
  superficial_sag: -0.001    # a slightly concave superficial aponeurosis
attachments:
  origin: {face: U0}         # the central aponeurosis, whole
  insertion: {tendon_edge: V1}
digitise: {layers: 5, fibres: 7, points: 8}
fit: {lattice: [5, 5, 5], degree: 3}
