segment:
  h_mm: 80
  w_mm: 90
  h_mm: 120
