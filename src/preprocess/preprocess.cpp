// Preprocessing (paper 2.1.2): voxel grid, then statistical outlier removal, timed per stage.
#include "cleanpath/preprocess/preprocess.hpp"

#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/log.hpp"

namespace cleanpath {

void validate(const PreprocessParams& p) {
  for (int d = 0; d < 3; ++d)
    if (!std::isfinite(p.voxel.leaf_mm[d]))
      fail("preprocess: voxel leaf size must be finite (<= 0 switches the voxel grid off)");
  if (p.sor.enabled) {
    if (p.sor.k < 1) fail("preprocess: sor_k must be >= 1, got " + std::to_string(p.sor.k));
    if (!std::isfinite(p.sor.std_mul) || p.sor.std_mul < 0)
      fail("preprocess: sor_std must be a finite number >= 0, got " + std::to_string(p.sor.std_mul));
  }
}

PreprocessResult preprocess(const PointCloud& cloud, const PreprocessParams& params) {
  validate(params);
  if (cloud.empty()) fail("preprocess: the cloud is empty");
  using Clock = std::chrono::steady_clock;
  PreprocessResult res;
  const PointCloud* current = &cloud;
  if (params.voxel.enabled()) {
    const auto t0 = Clock::now();
    res.cloud = voxel_grid(cloud, params.voxel);
    res.stages.push_back({"voxel_grid", cloud.size(), res.cloud.size(),
                          std::chrono::duration<double>(Clock::now() - t0).count()});
    log::debug("voxel grid: {} -> {} points", cloud.size(), res.cloud.size());
    current = &res.cloud;
  }
  if (params.sor.enabled) {
    const auto t0 = Clock::now();
    // Say what left too few points: a voxel grid can reduce a small or degenerate cloud (all
    // points in one voxel) to fewer than k + 1 points, which the bare count would hide.
    if (current != &cloud && current->size() <= static_cast<std::size_t>(params.sor.k))
      fail(fmt::format("outlier removal: the voxel grid left {} of {} points; sor_k = {} needs at least {} "
                       "(lower the voxel size or sor_k, or switch outlier removal off)",
                       current->size(), cloud.size(), params.sor.k, params.sor.k + 1));
    std::size_t removed = 0;
    const std::size_t in = current->size();
    if (current == &res.cloud) {
      removed = remove_statistical_outliers_in_place(res.cloud, params.sor, &res.dropped);  // no copy
    } else {
      res.cloud = remove_statistical_outliers(*current, params.sor, &removed, &res.dropped);
    }
    res.stages.push_back({"outlier_removal", in, res.cloud.size(),
                          std::chrono::duration<double>(Clock::now() - t0).count()});
    log::debug("outlier removal: {} removed", removed);
    current = &res.cloud;
  }
  if (current == &cloud) res.cloud = cloud;
  return res;
}

}  // namespace cleanpath
