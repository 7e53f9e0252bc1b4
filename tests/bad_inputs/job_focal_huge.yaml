tool:
  focal_mm: 1e300
