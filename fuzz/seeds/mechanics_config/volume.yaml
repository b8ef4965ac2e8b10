dt: 0.0005
volume:
  bulk_modulus: 2.0e9
