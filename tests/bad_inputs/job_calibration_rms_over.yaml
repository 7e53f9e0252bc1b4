robot:
  calibration: calib_rms_over.yaml
