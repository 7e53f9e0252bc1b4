segment:
  pixel_mm: 1e300
