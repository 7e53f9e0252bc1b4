#pragma once
// Statistical outlier removal, exactly paper 2.1.2 eqs. 1-4 (the method of PCL's
// StatisticalOutlierRemoval):
//   d_ij  Euclidean distance from Q_i to its j-th nearest neighbour, the point itself excluded (1)
//   d̄_i  = (1/k) Σ_j d_ij over its k nearest neighbours                                    (2)
//   μ     = (1/N) Σ_i d̄_i                                                                    (3)
//   σ     = sqrt( Σ_i (d̄_i − μ)² / (N − 1) )   (sample standard deviation)                  (4)
//   remove Q_i when d̄_i > T = μ + std_mul · σ.
// The paper uses k = 50 and std_mul = 1 (the defaults). Neighbours are exact (preprocess/neighbours);
// a duplicate of Q_i counts as a neighbour at distance 0. Deterministic for any thread count.

#include <cstddef>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath {

class NeighbourIndex;

struct OutlierRemovalParams {
  bool enabled = true;  ///< false: the cloud passes unchanged
  int k = 50;           ///< neighbours per point (paper: 50); >= 1
  double std_mul = 1.0; ///< threshold T = μ + std_mul·σ (paper: k = 1); >= 0
};

/// Per-point mean neighbour distance d̄_i (eq. 2) and the statistics of eqs. 3-4.
struct OutlierStats {
  std::vector<double> mean_distance;  ///< d̄_i, one per point
  double mu = 0, sigma = 0, threshold = 0;
};

/// Eqs. 1-4 on `cloud` with a prebuilt `index` over the same cloud. Throws Error when k < 1,
/// std_mul < 0 or not finite, or the cloud has fewer than k + 1 points (eq. 2 needs k neighbours
/// and eq. 4 needs N >= 2).
OutlierStats outlier_statistics(const PointCloud& cloud, const NeighbourIndex& index,
                                const OutlierRemovalParams& params);

/// The cloud without its statistical outliers (input order kept, attributes follow, faces
/// dropped). `removed` receives the number of points removed; `dropped` (optional) their
/// positions, in input order. Disabled: the cloud is returned unchanged. Errors as
/// outlier_statistics().
/// Limit: on a clean, randomly sampled scan the test still removes the sparsest points (with the
/// paper's k = 50, std_mul = 1: 15 % of a 150 k-point synthetic radome, in clumps that leave holes
/// of 15-20 mm); the surface model takes back those that lie on the part (plan/surface_model.hpp).
PointCloud remove_statistical_outliers(const PointCloud& cloud, const OutlierRemovalParams& params,
                                       std::size_t* removed = nullptr,
                                       std::vector<Eigen::Vector3f>* dropped = nullptr);

/// The same, in place (no copy of the cloud: the kept points are moved down, input order kept,
/// faces dropped). Returns the number of points removed. Disabled: the cloud is left unchanged.
std::size_t remove_statistical_outliers_in_place(PointCloud& cloud, const OutlierRemovalParams& params,
                                                 std::vector<Eigen::Vector3f>* dropped = nullptr);

}  // namespace cleanpath
