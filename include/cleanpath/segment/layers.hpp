#pragma once
// Height layers (paper 2.2.1, "Slicing in the Z-axis direction") and the meridian profile they
// are measured on. Part frame (+z the symmetry axis, base -> apex), mm.
//
// The meridian profile r(z) is measured from the cloud: points are binned by z (bin b, see
// profile_bin_mm), each bin gives one profile vertex (mean z, median distance from the axis), and
// a running median of 5 bins removes isolated bad bins (a stand, a flying cluster) while leaving
// any monotone profile untouched. The polyline starts at the lowest point's height (the first
// vertex extrapolated linearly down to it) and is closed at the highest point on the axis: the
// profile of a radome ends at its apex. Limit: an open-topped part (no apex) gets a spurious
// horizontal last segment; a scan missing its apex ends at its highest scanned point.
//
// Accuracy: each vertex lies within about b/2 of the true meridian (its z is the bin mean, its r
// the median over the bin's points, which for a surface sampled uniformly by area corresponds to
// a height inside the bin), and a polyline through points on a smooth curve has the curve's arc
// length up to O(b^2 * curvature); so band slant heights carry an error of order b/2 at each end.

#include <cstddef>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"
#include "cleanpath/segment/segment.hpp"

namespace cleanpath {

/// The measured meridian profile: vertices (z, r) with z ascending and the cumulative meridian
/// arc length s from the base (s[0] = 0).
struct Profile {
  std::vector<double> z, r, s;
  double bin_mm = 0;

  bool empty() const { return z.empty(); }
  double z_min() const { return z.front(); }
  double z_max() const { return z.back(); }
  /// Total meridian length S, base to apex.
  double length() const { return s.empty() ? 0.0 : s.back(); }
  /// Arc length s(z), clamped to [0, S].
  double arc_at(double zq) const;
  /// The inverse z(s), clamped to [z_min, z_max].
  double z_at_arc(double sq) const;
  /// Interpolated radius r(z); 0 outside.
  double radius_at(double zq) const;
  /// Lateral area of the full revolution between two heights: 2 pi * integral r ds (mm²).
  double area_between(double z0, double z1) const;
};

/// The profile bin used for a cloud of `n` points spanning `height_mm`: p/20 (p = h(1 - overlap)),
/// at least 0.5 mm and wide enough for about 50 points per bin on average, at most p/4.
double profile_bin_mm(const SegmentParams& params, std::size_t n, double height_mm);

/// Measures the profile (see the file comment). Throws Error for an empty cloud.
Profile measure_profile(const PointCloud& part_cloud, double bin_mm);

/// Paper layering: dh = p cos(theta), G = ceil(H / dh), Z_k = z_min + k dh (the last boundary is
/// the highest point). slant_mm of each layer is measured on the profile (it is not p where the
/// wall is not at theta). circumference_mm / sectors are left 0 (set by the sector stage).
std::vector<Layer> paper_layers(const Profile& profile, const SegmentParams& params);

/// Adaptive layering: G = ceil(S / p) layers of equal slant height p' = S / G <= p along the
/// measured meridian (so no band exceeds the cleaning range), boundaries z_k = z(k p'); the apex
/// cap is the last layer.
std::vector<Layer> adaptive_layers(const Profile& profile, const SegmentParams& params);

/// The layer holding height z (points below the first boundary go to layer 0, above the last to
/// the last layer). `layers` must be non-empty and contiguous.
int layer_of(const std::vector<Layer>& layers, double z);

/// Most layers segment() accepts (a smaller h would make a slice database no robot can run).
inline constexpr int kMaxLayers = 100000;

}  // namespace cleanpath
