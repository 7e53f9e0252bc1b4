plan:
  touch_up_min_mm2: -5
