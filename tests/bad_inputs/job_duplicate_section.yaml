segment:
  h_mm: 80
plan:
  mode: step
segment:
  w_mm: 90
