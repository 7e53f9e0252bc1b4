laser:
  spot_overlap: 0.9999999
