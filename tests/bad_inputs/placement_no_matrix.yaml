distance_mm: 1900
height_mm: 25
