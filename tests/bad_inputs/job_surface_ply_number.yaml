output:
  surface_ply: 3
