plan:
  mode: step
segment:
  h_mm: 1000
  w_mm: 1000
laser:
  rep_rate_khz: 1
  spot_mm: 0.01
