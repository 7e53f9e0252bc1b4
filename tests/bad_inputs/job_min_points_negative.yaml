segment:
  min_points: -2147483649
