// Statistical outlier removal, paper 2.1.2 eqs. 1-4.
#include "cleanpath/preprocess/outlier_removal.hpp"

#include <cmath>
#include <string>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/progress.hpp"
#include "cleanpath/preprocess/neighbours.hpp"

namespace cleanpath {
namespace {

void check(const OutlierRemovalParams& p) {
  if (p.k < 1) fail("outlier removal: k (neighbours per point) must be >= 1, got " + std::to_string(p.k));
  if (!std::isfinite(p.std_mul) || p.std_mul < 0)
    fail("outlier removal: std_mul must be a finite number >= 0, got " + std::to_string(p.std_mul));
}

}  // namespace

OutlierStats outlier_statistics(const PointCloud& cloud, const NeighbourIndex& index,
                                const OutlierRemovalParams& params) {
  check(params);
  const std::size_t n = cloud.size();
  const auto k = static_cast<std::size_t>(params.k);
  if (index.size() != n) fail("outlier removal: the neighbour index was built over another cloud");
  if (n < k + 1)
    fail("outlier removal: the cloud has " + std::to_string(n) + " points; k = " + std::to_string(k) +
         " needs at least " + std::to_string(k + 1));
  OutlierStats st;
  st.mean_distance.resize(n);
  Progress progress("outlier removal", n);
  // Eqs. 1-2: d̄_i = (1/k) Σ_j d_ij, summed nearest first (the order is fixed, so is the result).
  index.for_each_knn_distances(k, [&](std::size_t i, std::span<const double> nb) {
    double sum = 0;
    for (double d2 : nb) sum += std::sqrt(d2);
    st.mean_distance[i] = sum / static_cast<double>(k);
  }, &progress);
  // Eq. 3 (μ) and eq. 4 (σ, sample standard deviation), summed in index order.
  double sum = 0;
  for (double d : st.mean_distance) sum += d;
  st.mu = sum / static_cast<double>(n);
  double sq = 0;
  for (double d : st.mean_distance) sq += (d - st.mu) * (d - st.mu);
  st.sigma = std::sqrt(sq / static_cast<double>(n - 1));
  st.threshold = st.mu + params.std_mul * st.sigma;
  return st;
}

PointCloud remove_statistical_outliers(const PointCloud& cloud, const OutlierRemovalParams& params,
                                       std::size_t* removed) {
  check(params);
  if (removed) *removed = 0;
  if (!params.enabled) return cloud;
  const NeighbourIndex index(cloud);
  const OutlierStats st = outlier_statistics(cloud, index, params);
  // T = μ + k·σ; remove d̄_i > T.
  std::vector<std::uint8_t> keep(cloud.size());
  std::size_t gone = 0;
  for (std::size_t i = 0; i < keep.size(); ++i) {
    keep[i] = st.mean_distance[i] <= st.threshold ? 1 : 0;
    gone += 1 - keep[i];
  }
  PointCloud out = cloud;
  out.filter(keep);
  if (removed) *removed = gone;
  return out;
}

}  // namespace cleanpath
