// Statistical outlier removal, paper 2.1.2 eqs. 1-4.
#include "cleanpath/preprocess/outlier_removal.hpp"

#include <cmath>
#include <span>
#include <string>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/progress.hpp"
#include "cleanpath/preprocess/neighbours.hpp"
#include "core/memory.hpp"

namespace cleanpath {
namespace {

/// Σ sqrt(v_j) in the order described at its use: ((s0 + s1) + (s2 + s3)) + v_{4m} + ..., with
/// s_r = Σ sqrt(v_j) over j ≡ r (mod 4), j < 4m, m = size / 4, each in increasing j.
double sum_of_roots(std::span<const double> v) {
  const std::size_t m4 = v.size() / 4 * 4;
  double total;
#if defined(__SSE2__)
  __m128d a = _mm_setzero_pd(), b = _mm_setzero_pd();  // (s0, s1), (s2, s3)
  for (std::size_t j = 0; j < m4; j += 4) {
    a = _mm_add_pd(a, _mm_sqrt_pd(_mm_loadu_pd(v.data() + j)));
    b = _mm_add_pd(b, _mm_sqrt_pd(_mm_loadu_pd(v.data() + j + 2)));
  }
  total = (_mm_cvtsd_f64(a) + _mm_cvtsd_f64(_mm_unpackhi_pd(a, a))) +
          (_mm_cvtsd_f64(b) + _mm_cvtsd_f64(_mm_unpackhi_pd(b, b)));
#else
  double s[4] = {0, 0, 0, 0};
  for (std::size_t j = 0; j < m4; j += 4)
    for (int r = 0; r < 4; ++r) s[r] += std::sqrt(v[j + r]);
  total = (s[0] + s[1]) + (s[2] + s[3]);
#endif
  for (std::size_t j = m4; j < v.size(); ++j) total += std::sqrt(v[j]);
  return total;
}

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
  resize_fresh(st.mean_distance, n);
  Progress progress("outlier removal", n);
  // Eqs. 1-2: d̄_i = (1/k) Σ_j d_ij over the distances nearest first, summed in a fixed order (so
  // the result is fixed): four running sums over j mod 4, combined pairwise, then the last k mod 4
  // (one running sum would be a chain of k dependent additions per point).
  index.for_each_knn_distances(k, [&](std::size_t i, std::span<const double> nb) {
    st.mean_distance[i] = sum_of_roots(nb) / static_cast<double>(k);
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

namespace {

/// keep[i] = d̄_i <= T (T = μ + k·σ; remove d̄_i > T); returns the number removed.
std::size_t keep_mask(const PointCloud& cloud, const OutlierRemovalParams& params,
                      std::vector<std::uint8_t>& keep) {
  NeighbourIndexParams ip;
  ip.k_hint = static_cast<std::size_t>(params.k);
  const NeighbourIndex index(cloud, ip);
  const OutlierStats st = outlier_statistics(cloud, index, params);
  keep.resize(cloud.size());
  std::size_t gone = 0;
  for (std::size_t i = 0; i < keep.size(); ++i) {
    keep[i] = st.mean_distance[i] <= st.threshold ? 1 : 0;
    gone += 1 - keep[i];
  }
  return gone;
}

void collect_dropped(const PointCloud& cloud, const std::vector<std::uint8_t>& keep, std::size_t gone,
                     std::vector<Eigen::Vector3f>& dropped) {
  dropped.reserve(gone);
  for (std::size_t i = 0; i < keep.size(); ++i)
    if (!keep[i]) dropped.push_back(cloud.positions[i]);
}

}  // namespace

PointCloud remove_statistical_outliers(const PointCloud& cloud, const OutlierRemovalParams& params,
                                       std::size_t* removed, std::vector<Eigen::Vector3f>* dropped) {
  check(params);
  if (removed) *removed = 0;
  if (dropped) dropped->clear();
  if (!params.enabled) return cloud;
  std::vector<std::uint8_t> keep;
  const std::size_t gone = keep_mask(cloud, params, keep);
  if (dropped) collect_dropped(cloud, keep, gone, *dropped);
  // The kept points straight into a fresh cloud (not copy-then-filter: fresh pages are expensive).
  const std::size_t kept = cloud.size() - gone;
  PointCloud out;
  resize_fresh(out.positions, kept);
  if (cloud.has_normals()) resize_fresh(out.normals, kept);
  if (cloud.has_colors()) resize_fresh(out.colors, kept);
  if (cloud.has_intensity()) resize_fresh(out.intensity, kept);
  for (std::size_t i = 0, o = 0; i < keep.size(); ++i) {
    if (!keep[i]) continue;
    out.positions[o] = cloud.positions[i];
    if (cloud.has_normals()) out.normals[o] = cloud.normals[i];
    if (cloud.has_colors()) out.colors[o] = cloud.colors[i];
    if (cloud.has_intensity()) out.intensity[o] = cloud.intensity[i];
    ++o;
  }
  if (removed) *removed = gone;
  return out;
}

std::size_t remove_statistical_outliers_in_place(PointCloud& cloud, const OutlierRemovalParams& params,
                                                 std::vector<Eigen::Vector3f>* dropped) {
  check(params);
  if (dropped) dropped->clear();
  if (!params.enabled) return 0;
  std::vector<std::uint8_t> keep;
  const std::size_t gone = keep_mask(cloud, params, keep);
  if (dropped) collect_dropped(cloud, keep, gone, *dropped);
  cloud.filter(keep);
  return gone;
}

}  // namespace cleanpath
