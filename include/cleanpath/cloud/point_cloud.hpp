#pragma once
// The point cloud every stage works on. Positions are float32 in millimetres (internal unit);
// normals, colours and intensity are optional (empty, or one per point); `faces` is non-empty only
// for a mesh read from a file (triangles indexing positions).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace cleanpath {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

using Triangle = std::array<std::uint32_t, 3>;

struct PointCloud {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;  ///< empty or positions.size()
  std::vector<Rgb> colors;               ///< empty or positions.size()
  std::vector<float> intensity;          ///< empty or positions.size()
  std::vector<Triangle> faces;           ///< mesh faces (empty for a plain cloud)

  std::size_t size() const { return positions.size(); }
  bool empty() const { return positions.empty(); }
  bool has_normals() const { return !normals.empty(); }
  bool has_colors() const { return !colors.empty(); }
  bool has_intensity() const { return !intensity.empty(); }
  bool is_mesh() const { return !faces.empty(); }

  /// True when every attribute is empty or has one entry per point, and faces index valid points.
  bool consistent() const;
  /// Keep the points whose `keep[i]` is true, in order (attributes follow; faces dropped).
  void filter(const std::vector<std::uint8_t>& keep);
  /// Append point `i` of `other` (which must have the same attributes as this cloud).
  void push_from(const PointCloud& other, std::size_t i);
};

struct Aabb {
  Eigen::Vector3f min{Eigen::Vector3f::Constant(0)};
  Eigen::Vector3f max{Eigen::Vector3f::Constant(0)};
  bool valid = false;  ///< false for an empty cloud
  Eigen::Vector3f extent() const { return valid ? Eigen::Vector3f(max - min) : Eigen::Vector3f::Zero(); }
};

/// Axis-aligned bounding box of the positions (parallel, exact).
Aabb bounding_box(const PointCloud& cloud);

/// Remove points whose position has a NaN or infinite coordinate; faces touching a removed point
/// are removed and the rest re-indexed. Returns the number of points removed.
std::size_t drop_non_finite(PointCloud& cloud);

/// Multiply positions by `factor` (unit conversion).
void scale(PointCloud& cloud, float factor);

/// Apply a rigid (or any affine) transform to positions; normals are rotated.
void transform(PointCloud& cloud, const Eigen::Isometry3d& T);

}  // namespace cleanpath
