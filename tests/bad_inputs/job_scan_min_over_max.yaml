scan:
  min_size_mm: 20000
  max_size_mm: 15000
