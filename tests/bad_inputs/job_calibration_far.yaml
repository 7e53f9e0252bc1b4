robot:
  calibration: [1, 0, 0, 0,  0, 1, 0, 1e300,  0, 0, 1, 0,  0, 0, 0, 1]
