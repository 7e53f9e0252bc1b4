laser:
  power_w: 0
