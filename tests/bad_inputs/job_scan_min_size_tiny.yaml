scan:
  min_size_mm: 0.1
