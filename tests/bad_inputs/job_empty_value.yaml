segment:
  h_mm:
