safety:
  min_coverage: 1.5
