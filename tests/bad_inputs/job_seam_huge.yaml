segment:
  seam_mm: 60
