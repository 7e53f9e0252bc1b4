laser:
  rep_rate_khz: 1
  spot_mm: 0.01
  spot_overlap: 0.95
