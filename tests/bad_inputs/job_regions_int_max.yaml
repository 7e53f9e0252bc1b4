robot:
  regions: 2147483647
