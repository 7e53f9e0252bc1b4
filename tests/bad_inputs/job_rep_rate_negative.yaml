laser:
  rep_rate_khz: -1e300
