segment:
  h_mm: 1e20
