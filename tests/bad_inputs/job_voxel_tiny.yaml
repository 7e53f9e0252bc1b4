preprocess:
  voxel_mm: 1e-300
