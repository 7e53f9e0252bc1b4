align:
  azimuth_ref: [1e300, 0, 0]
