robot:
  calibration: calib_duplicate_matrix.yaml
