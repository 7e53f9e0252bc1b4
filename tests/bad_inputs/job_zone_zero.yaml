output:
  zone_mm: 0
