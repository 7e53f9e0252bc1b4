segment:
  h_mm: 10
  pixel_mm: 5
