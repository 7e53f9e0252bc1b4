tool:
 ? focal_mm: 5
