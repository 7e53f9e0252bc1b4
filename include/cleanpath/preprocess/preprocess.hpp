#pragma once
// Preprocessing (paper 2.1.2): voxel-grid downsampling, then statistical outlier removal. The
// job keys preprocess.voxel_mm / voxel_xyz_mm / sor / sor_k / sor_std map onto PreprocessParams.

#include <cstddef>
#include <string>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"
#include "cleanpath/preprocess/outlier_removal.hpp"
#include "cleanpath/preprocess/voxel_grid.hpp"

namespace cleanpath {

struct PreprocessParams {
  VoxelGridParams voxel;
  OutlierRemovalParams sor;
};

/// What one stage did: "voxel_grid" or "outlier_removal".
struct StageStats {
  std::string name;
  std::size_t points_in = 0, points_out = 0;
  double seconds = 0;  ///< wall time of the stage
};

struct PreprocessResult {
  PointCloud cloud;
  std::vector<StageStats> stages;  ///< the stages that ran, in order (a disabled stage is absent)
  /// The positions the outlier removal dropped (input frame, input order): the surface model's
  /// support map takes back those that lie on the part (plan/surface_model.hpp).
  std::vector<Eigen::Vector3f> dropped;
};

/// Voxel grid (if enabled), then outlier removal (if enabled). Throws Error for an empty cloud and
/// for the bad parameters listed in voxel_grid.hpp / outlier_removal.hpp (checked before any work).
PreprocessResult preprocess(const PointCloud& cloud, const PreprocessParams& params);

/// Throws Error (naming the parameter) when the parameters are invalid; called by preprocess().
void validate(const PreprocessParams& params);

}  // namespace cleanpath
