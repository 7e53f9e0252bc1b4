robot:
  home_deg: [0, 0, 30]
