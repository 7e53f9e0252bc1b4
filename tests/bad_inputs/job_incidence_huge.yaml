safety:
  max_incidence_deg: 1e300
