robot:
  placement: placement_ok.yaml
  calibration: [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]
