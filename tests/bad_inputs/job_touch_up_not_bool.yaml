plan:
  touch_up: maybe
