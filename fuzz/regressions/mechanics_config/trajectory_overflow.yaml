insertion:
  trajectory: [[-1.0e308, -1.0e308], [1.0e308, 1.0e308]]
