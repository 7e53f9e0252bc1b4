scan_to_robot:
  - [0, -1, 0, 2200]
  - [1, 0, 0, 0]
  - [0, 0, 1, 25]
  - [0, 0, 0, 1]
rms_mm: 8.25
max_residual_mm: 26.9
pairs: 10
