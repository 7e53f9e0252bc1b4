#pragma once
// Voxel-grid downsampling (paper 2.1.2, first step; the method of PCL's VoxelGrid).
//
// Space is cut into axis-aligned boxes of leaf_mm (per axis) anchored at the coordinate origin:
// point p falls in voxel (floor(p.x / leaf.x), floor(p.y / leaf.y), floor(p.z / leaf.z)), computed
// in double. Every occupied voxel gives one output point: the centroid of its points. Attributes
// are averaged: colour (rounded to nearest), intensity, and normals (the mean renormalised; a mean
// of length < 1e-12, e.g. two opposite normals, gives the zero vector). Faces are dropped.
//
// Limits and guarantees:
//  - Any coordinate range: voxel indices are 64-bit; when the occupied index box does not fit a
//    64-bit linear key the grid falls back to comparing index triples (slower, same output).
//    Only a leaf so small that an index exceeds +-2^62 is refused (clear Error).
//  - Output order is deterministic: voxels sorted by (z, y, x) index; within a voxel points are
//    summed in input order, so the bytes do not depend on the thread count.
//  - Sums are in double: no precision loss for millions of points per voxel.

#include <Eigen/Core>

#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath {

struct VoxelGridParams {
  /// Leaf size per axis (mm). Any component <= 0: no voxel filter (the cloud is returned as is).
  Eigen::Vector3d leaf_mm{3.0, 3.0, 3.0};
  /// True when the filter is switched on (every component > 0).
  bool enabled() const { return leaf_mm.x() > 0 && leaf_mm.y() > 0 && leaf_mm.z() > 0; }
};

/// One centroid per occupied voxel (see above). Throws Error for a non-finite leaf, or one so small
/// that voxel indices would exceed 2^62 for this cloud. An empty cloud gives an empty cloud.
PointCloud voxel_grid(const PointCloud& cloud, const VoxelGridParams& params);

}  // namespace cleanpath
