laser:
  rep_rate_khz: 0
