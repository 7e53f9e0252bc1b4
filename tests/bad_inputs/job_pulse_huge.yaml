laser:
  pulse_ns: 1e300
