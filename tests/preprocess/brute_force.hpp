#pragma once
// Brute-force references for the preprocess tests: O(n^2) neighbours with the engine's distance
// formula and tie rule, the eqs. 1-4 statistics, and a std::map voxel grid.
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <tuple>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"
#include "cleanpath/preprocess/neighbours.hpp"

namespace cleanpath::test {

inline double bf_dist2(const Eigen::Vector3f& a, const Eigen::Vector3d& q) {
  const double dx = double{a.x()} - q.x(), dy = double{a.y()} - q.y(), dz = double{a.z()} - q.z();
  return dx * dx + dy * dy + dz * dz;
}

inline bool bf_less(const Neighbour& a, const Neighbour& b) {
  return a.dist2 < b.dist2 || (a.dist2 == b.dist2 && a.index < b.index);
}

/// Every point but `self` (pass SIZE_MAX for none) with its squared distance to q, unsorted.
inline std::vector<Neighbour> bf_all(const PointCloud& c, const Eigen::Vector3d& q, std::size_t self) {
  std::vector<Neighbour> all;
  all.reserve(c.size());
  for (std::size_t j = 0; j < c.size(); ++j)
    if (j != self) all.push_back({static_cast<std::uint32_t>(j), bf_dist2(c.positions[j], q)});
  return all;
}

/// The k nearest by (distance, index).
inline std::vector<Neighbour> bf_knn(const PointCloud& c, const Eigen::Vector3d& q, std::size_t k,
                                     std::size_t self = SIZE_MAX) {
  auto all = bf_all(c, q, self);
  if (all.size() > k) {
    std::nth_element(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end(), bf_less);
    all.resize(k);
  }
  std::sort(all.begin(), all.end(), bf_less);
  return all;
}

/// Every point within distance r (d2 <= r*r), sorted by (distance, index).
inline std::vector<Neighbour> bf_radius(const PointCloud& c, const Eigen::Vector3d& q, double r,
                                        std::size_t self = SIZE_MAX) {
  std::vector<Neighbour> in;
  for (const auto& nb : bf_all(c, q, self))
    if (nb.dist2 <= r * r) in.push_back(nb);
  std::sort(in.begin(), in.end(), bf_less);
  return in;
}

/// Points on a noisy sphere shell of radius R (mm), plus `outliers` far points.
inline PointCloud shell_cloud(std::size_t n, std::size_t outliers, std::uint64_t seed, double R = 100.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    d.normalize();
    c.positions.push_back((d * (R + 0.3 * g(rng))).cast<float>());
  }
  for (std::size_t i = 0; i < outliers; ++i)
    c.positions.push_back(Eigen::Vector3f(static_cast<float>(3 * R * u(rng)), static_cast<float>(3 * R * u(rng)),
                                          static_cast<float>(3 * R * u(rng))));
  return c;
}

/// Points on an integer lattice (many exact distance ties), shuffled, with some duplicates.
inline PointCloud lattice_cloud(int side, std::uint64_t seed) {
  PointCloud c;
  for (int z = 0; z < side; ++z)
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x) c.positions.emplace_back(float(x), float(y), float(z));
  for (int i = 0; i < side * 3; ++i) c.positions.push_back(c.positions[static_cast<std::size_t>(i * 7) % c.positions.size()]);
  std::mt19937_64 rng(seed);
  std::shuffle(c.positions.begin(), c.positions.end(), rng);
  return c;
}

/// Uniform points in a cube of edge `edge` (mm).
inline PointCloud cube_cloud(std::size_t n, std::uint64_t seed, double edge = 50.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, edge);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i)
    c.positions.emplace_back(static_cast<float>(u(rng)), static_cast<float>(u(rng)), static_cast<float>(u(rng)));
  return c;
}

}  // namespace cleanpath::test
