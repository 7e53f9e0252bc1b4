// Voxel-grid downsampling (paper 2.1.2): sort points by voxel key, one centroid per run.
#include "cleanpath/preprocess/voxel_grid.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>

#include "cleanpath/core/error.hpp"
#include "core/memory.hpp"
#include "huge_vector.hpp"
#include "radix_sort.hpp"

namespace cleanpath {
namespace {

constexpr double kMaxIndex = 4611686018427387904.0;  // 2^62
constexpr std::size_t kGrain = 16384;

struct IndexBox {
  std::int64_t lo[3] = {std::numeric_limits<std::int64_t>::max(), std::numeric_limits<std::int64_t>::max(),
                        std::numeric_limits<std::int64_t>::max()};
  std::int64_t hi[3] = {std::numeric_limits<std::int64_t>::min(), std::numeric_limits<std::int64_t>::min(),
                        std::numeric_limits<std::int64_t>::min()};
  std::size_t bad = std::numeric_limits<std::size_t>::max();  // first point with an out-of-range index
};

/// Voxel index of coordinate v for leaf l; NaN-safe (a non-finite v gives a value out of range).
inline double voxel_index(float v, double l) { return std::floor(static_cast<double>(v) / l); }

/// Sums one voxel's points (slots [b, e) of `order`) into `out` at `v`.
void centroid(const PointCloud& in, const std::uint32_t* order, std::size_t b, std::size_t e,
              std::size_t n, PointCloud& out, std::size_t v) {
  const double cnt = static_cast<double>(e - b);
  double sx = 0, sy = 0, sz = 0;
  // The points are read in voxel order, i.e. scattered: prefetch a few slots ahead (a hint only).
  constexpr std::size_t kAhead = 24;
  for (std::size_t s = b; s < e && s + kAhead < n; ++s) {
    __builtin_prefetch(in.positions.data() + order[s + kAhead]);
    if (in.has_normals()) __builtin_prefetch(in.normals.data() + order[s + kAhead]);
  }
  for (std::size_t s = b; s < e; ++s) {
    const Eigen::Vector3f& p = in.positions[order[s]];
    sx += p.x(), sy += p.y(), sz += p.z();
  }
  out.positions[v] = Eigen::Vector3f(static_cast<float>(sx / cnt), static_cast<float>(sy / cnt),
                                     static_cast<float>(sz / cnt));
  if (in.has_normals()) {
    Eigen::Vector3d sn = Eigen::Vector3d::Zero();
    for (std::size_t s = b; s < e; ++s) sn += in.normals[order[s]].cast<double>();
    const double len = sn.norm();
    out.normals[v] = len > 1e-12 * cnt ? Eigen::Vector3f((sn / len).cast<float>()) : Eigen::Vector3f::Zero();
  }
  if (in.has_colors()) {
    std::uint64_t r = 0, g = 0, bl = 0;
    for (std::size_t s = b; s < e; ++s) {
      const Rgb& c = in.colors[order[s]];
      r += c.r, g += c.g, bl += c.b;
    }
    auto avg = [&](std::uint64_t sum) {
      return static_cast<std::uint8_t>(std::lround(static_cast<double>(sum) / cnt));
    };
    out.colors[v] = Rgb{avg(r), avg(g), avg(bl)};
  }
  if (in.has_intensity()) {
    double si = 0;
    for (std::size_t s = b; s < e; ++s) si += in.intensity[order[s]];
    out.intensity[v] = static_cast<float>(si / cnt);
  }
}

}  // namespace

PointCloud voxel_grid(const PointCloud& cloud, const VoxelGridParams& params) {
  const Eigen::Vector3d leaf = params.leaf_mm;
  for (int d = 0; d < 3; ++d)
    if (!std::isfinite(leaf[d]))
      fail("voxel grid: leaf size must be finite, got " + std::to_string(leaf[d]) + " mm");
  if (!params.enabled()) return cloud;
  const std::size_t n = cloud.size();
  if (n >= std::numeric_limits<std::uint32_t>::max())
    fail("voxel grid: " + std::to_string(n) + " points is more than the 4294967294 supported");
  if (!cloud.consistent()) fail("voxel grid: the cloud's attributes do not match its point count");
  PointCloud out;
  if (n == 0) return out;

  // Pass 1: the box of occupied voxel indices. floor(v / leaf) is monotonic in v (IEEE division
  // is), so the box is the voxel index of the float min / max per axis: no division per point.
  // Non-finite coordinates or indices beyond 2^62 are found by the per-point pass below, which
  // names the first offending point.
  struct MinMax {
    float lo[3] = {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
                   std::numeric_limits<float>::infinity()};
    float hi[3] = {-std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                   -std::numeric_limits<float>::infinity()};
    bool finite = true;
  };
  const MinMax mm = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, kGrain), MinMax{},
      [&](const tbb::blocked_range<std::size_t>& r, MinMax b) {
        for (std::size_t i = r.begin(); i < r.end(); ++i)
          for (int d = 0; d < 3; ++d) {
            const float v = cloud.positions[i][d];
            b.finite &= std::isfinite(v);
            b.lo[d] = std::min(b.lo[d], v);
            b.hi[d] = std::max(b.hi[d], v);
          }
        return b;
      },
      [](MinMax a, const MinMax& b) {
        for (int d = 0; d < 3; ++d) a.lo[d] = std::min(a.lo[d], b.lo[d]), a.hi[d] = std::max(a.hi[d], b.hi[d]);
        a.finite &= b.finite;
        return a;
      });
  IndexBox box;
  bool box_ok = mm.finite;
  for (int d = 0; d < 3 && box_ok; ++d) {
    const double flo = voxel_index(mm.lo[d], leaf[d]), fhi = voxel_index(mm.hi[d], leaf[d]);
    box_ok = std::abs(flo) < kMaxIndex && std::abs(fhi) < kMaxIndex;
    if (!box_ok) break;  // out of int64 range: converting would be undefined; the pass below reports it
    box.lo[d] = static_cast<std::int64_t>(flo);
    box.hi[d] = static_cast<std::int64_t>(fhi);
  }
  if (!box_ok) box = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, kGrain), IndexBox{},
      [&](const tbb::blocked_range<std::size_t>& r, IndexBox b) {
        for (std::size_t i = r.begin(); i < r.end(); ++i)
          for (int d = 0; d < 3; ++d) {
            const double f = voxel_index(cloud.positions[i][d], leaf[d]);
            if (!(std::abs(f) < kMaxIndex)) {
              b.bad = std::min(b.bad, i);
              continue;
            }
            const auto v = static_cast<std::int64_t>(f);
            b.lo[d] = std::min(b.lo[d], v);
            b.hi[d] = std::max(b.hi[d], v);
          }
        return b;
      },
      [](IndexBox a, const IndexBox& b) {
        for (int d = 0; d < 3; ++d) a.lo[d] = std::min(a.lo[d], b.lo[d]), a.hi[d] = std::max(a.hi[d], b.hi[d]);
        a.bad = std::min(a.bad, b.bad);
        return a;
      });
  if (box.bad != std::numeric_limits<std::size_t>::max()) {
    const Eigen::Vector3f& p = cloud.positions[box.bad];
    fail("voxel grid: point " + std::to_string(box.bad) + " (" + std::to_string(p.x()) + ", " +
         std::to_string(p.y()) + ", " + std::to_string(p.z()) +
         ") is not finite or gives a voxel index beyond 2^62 for this leaf size; use a larger leaf");
  }
  const std::uint64_t ex = static_cast<std::uint64_t>(box.hi[0] - box.lo[0]) + 1,
                      ey = static_cast<std::uint64_t>(box.hi[1] - box.lo[1]) + 1,
                      ez = static_cast<std::uint64_t>(box.hi[2] - box.lo[2]) + 1;
  std::uint64_t exy = 0, cells = 0;
  const bool linear = !__builtin_mul_overflow(ex, ey, &exy) && !__builtin_mul_overflow(exy, ez, &cells);

  // Pass 2: order the points by voxel (z, y, x) index; stable, so a voxel's points stay in input
  // order. The linear key ix + ex * (iy + ey * iz) has exactly that order.
  // Large fresh arrays go to huge pages first (core/memory.hpp: first-touch faults of 4 KiB pages
  // cost more than the sort itself).
  detail::HugeVector<std::uint32_t> order(n);
  detail::HugeVector<std::size_t> run_start;  // first slot of each voxel, then n
  run_start.reserve(n + 1);
  auto key_of = [&](std::size_t i) {
    const auto ix = static_cast<std::uint64_t>(static_cast<std::int64_t>(voxel_index(cloud.positions[i].x(), leaf.x())) - box.lo[0]);
    const auto iy = static_cast<std::uint64_t>(static_cast<std::int64_t>(voxel_index(cloud.positions[i].y(), leaf.y())) - box.lo[1]);
    const auto iz = static_cast<std::uint64_t>(static_cast<std::int64_t>(voxel_index(cloud.positions[i].z(), leaf.z())) - box.lo[2]);
    return ix + ex * (iy + ey * iz);
  };
  auto sort_linear = [&](auto key_type_tag) {
    using Key = decltype(key_type_tag);
    detail::HugeVector<Key> keys(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        keys[i] = static_cast<Key>(key_of(i));
        order[i] = static_cast<std::uint32_t>(i);
      }
    });
    detail::radix_sort_pairs(keys, order, static_cast<Key>(cells - 1));
    for (std::size_t s = 0; s < n; ++s)
      if (s == 0 || keys[s] != keys[s - 1]) run_start.push_back(s);
  };
  if (linear && cells <= std::numeric_limits<std::uint32_t>::max()) {
    sort_linear(std::uint32_t{});
  } else if (linear) {
    sort_linear(std::uint64_t{});
  } else {
    // Index box wider than 2^64 voxels (e.g. 0.001 mm leaf over kilometres): compare triples.
    struct Triple {
      std::int64_t z, y, x;
      auto operator<=>(const Triple&) const = default;
    };
    std::vector<Triple> t(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        const Eigen::Vector3f& p = cloud.positions[i];
        t[i] = {static_cast<std::int64_t>(voxel_index(p.z(), leaf.z())),
                static_cast<std::int64_t>(voxel_index(p.y(), leaf.y())),
                static_cast<std::int64_t>(voxel_index(p.x(), leaf.x()))};
      }
    });
    std::iota(order.begin(), order.end(), std::uint32_t{0});
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return t[a] < t[b]; });
    for (std::size_t s = 0; s < n; ++s)
      if (s == 0 || t[order[s]] != t[order[s - 1]]) run_start.push_back(s);
  }
  run_start.push_back(n);

  // Pass 3: one centroid per voxel, in voxel order (each voxel independent: any partition works).
  const std::size_t voxels = run_start.size() - 1;
  resize_fresh(out.positions, voxels);
  if (cloud.has_normals()) resize_fresh(out.normals, voxels);
  if (cloud.has_colors()) resize_fresh(out.colors, voxels);
  if (cloud.has_intensity()) resize_fresh(out.intensity, voxels);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, voxels, 4096), [&](const auto& r) {
    for (std::size_t v = r.begin(); v < r.end(); ++v)
      centroid(cloud, order.data(), run_start[v], run_start[v + 1], n, out, v);
  });
  return out;
}

}  // namespace cleanpath
