turntable:
  mode: spinning
