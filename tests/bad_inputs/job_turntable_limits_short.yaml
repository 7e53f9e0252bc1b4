turntable:
  limits_deg: [-90, 90]
