robot:
  turn_time_s: 1e300
