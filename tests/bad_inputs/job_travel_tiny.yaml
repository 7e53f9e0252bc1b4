plan:
  travel_speed_mm_s: 1e-9
