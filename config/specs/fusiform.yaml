# A fusiform muscle (biceps-like belly): fibres run the whole belly, end to end.
format: myolattice-spec
version: 1
name: fusiform
architecture: fusiform
belly:
  length: 0.10                     # (m)
  width: [0.012, 0.030, 0.014]     # proximal, middle, distal (m): quadratic through them
  thickness: [0.008, 0.020, 0.010]
curvature:
  bow: 0.004                       # the centre line bows 4 mm at mid-length
attachments:
  origin: {face: U0}               # the whole proximal end plate
  insertion: {tendon_edge: U1}     # the whole distal end pulls
digitise: {layers: 6, fibres: 6, points: 11}
fit: {lattice: [6, 5, 5], degree: 3}
