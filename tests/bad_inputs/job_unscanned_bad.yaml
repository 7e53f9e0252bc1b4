plan:
  unscanned: extrapolate
