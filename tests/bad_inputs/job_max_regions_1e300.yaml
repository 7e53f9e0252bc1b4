robot:
  max_regions: 1e300
