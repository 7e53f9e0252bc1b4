plan:
  travel_speed_mm_s: 10
  transition_speed_factor: 0.01
