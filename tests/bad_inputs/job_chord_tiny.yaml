plan:
  chord_tol_mm: 1e-12
