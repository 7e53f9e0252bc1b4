#include "cleanpath/cloud/point_cloud.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <cmath>
#include <limits>

namespace cleanpath {

bool PointCloud::consistent() const {
  const std::size_t n = positions.size();
  if (!normals.empty() && normals.size() != n) return false;
  if (!colors.empty() && colors.size() != n) return false;
  if (!intensity.empty() && intensity.size() != n) return false;
  for (const auto& f : faces)
    for (auto v : f)
      if (v >= n) return false;
  return true;
}

void PointCloud::filter(const std::vector<std::uint8_t>& keep) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (!keep[i]) continue;
    positions[out] = positions[i];
    if (!normals.empty()) normals[out] = normals[i];
    if (!colors.empty()) colors[out] = colors[i];
    if (!intensity.empty()) intensity[out] = intensity[i];
    ++out;
  }
  positions.resize(out);
  if (!normals.empty()) normals.resize(out);
  if (!colors.empty()) colors.resize(out);
  if (!intensity.empty()) intensity.resize(out);
  faces.clear();
}

void PointCloud::push_from(const PointCloud& other, std::size_t i) {
  positions.push_back(other.positions[i]);
  if (!other.normals.empty()) normals.push_back(other.normals[i]);
  if (!other.colors.empty()) colors.push_back(other.colors[i]);
  if (!other.intensity.empty()) intensity.push_back(other.intensity[i]);
}

Aabb bounding_box(const PointCloud& cloud) {
  Aabb box;
  if (cloud.empty()) return box;
  using Pair = std::pair<Eigen::Vector3f, Eigen::Vector3f>;
  const float inf = std::numeric_limits<float>::infinity();
  const Pair init{Eigen::Vector3f::Constant(inf), Eigen::Vector3f::Constant(-inf)};
  // min/max are exact and order-independent, so TBB's adaptive partition is fine here.
  const Pair r = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, cloud.size(), 1 << 16), init,
      [&](const tbb::blocked_range<std::size_t>& range, Pair acc) {
        for (std::size_t i = range.begin(); i < range.end(); ++i) {
          acc.first = acc.first.cwiseMin(cloud.positions[i]);
          acc.second = acc.second.cwiseMax(cloud.positions[i]);
        }
        return acc;
      },
      [](const Pair& a, const Pair& b) {
        return Pair{a.first.cwiseMin(b.first), a.second.cwiseMax(b.second)};
      });
  box.min = r.first;
  box.max = r.second;
  box.valid = true;
  return box;
}

std::size_t drop_non_finite(PointCloud& cloud) {
  const std::size_t n = cloud.size();
  std::vector<std::uint8_t> keep(n, 1);
  std::size_t dropped = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!cloud.positions[i].allFinite()) {
      keep[i] = 0;
      ++dropped;
    }
  }
  if (dropped == 0) return 0;
  std::vector<Triangle> faces;
  if (cloud.is_mesh()) {
    std::vector<std::uint32_t> remap(n, std::numeric_limits<std::uint32_t>::max());
    std::uint32_t next = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (keep[i]) remap[i] = next++;
    faces.reserve(cloud.faces.size());
    for (const auto& f : cloud.faces) {
      if (!keep[f[0]] || !keep[f[1]] || !keep[f[2]]) continue;
      faces.push_back({remap[f[0]], remap[f[1]], remap[f[2]]});
    }
  }
  cloud.filter(keep);
  cloud.faces = std::move(faces);
  return dropped;
}

void scale(PointCloud& cloud, float factor) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size(), 1 << 16),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i < r.end(); ++i) cloud.positions[i] *= factor;
                    });
}

void transform(PointCloud& cloud, const Eigen::Isometry3d& T) {
  // In double: a scan far from its origin (metres of translation) keeps its float resolution.
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size(), 1 << 16),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i < r.end(); ++i) {
                        cloud.positions[i] = (R * cloud.positions[i].cast<double>() + t).cast<float>();
                        if (cloud.has_normals())
                          cloud.normals[i] = (R * cloud.normals[i].cast<double>()).cast<float>();
                      }
                    });
}

}  // namespace cleanpath
