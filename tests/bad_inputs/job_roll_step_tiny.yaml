robot:
  roll_step_deg: 1e-9
