plan:
  bridge_gap_mm: -5
