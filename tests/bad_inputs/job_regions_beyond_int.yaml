robot:
  regions: 2147483648
