segment:
  overlap: 0.9999999
