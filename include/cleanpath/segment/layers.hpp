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
  /// Arc length of the first measured vertex: the profile below it is extrapolated down to the
  /// lowest point (a few low points, a stand's edge), not measured.
  double base_arc = 0;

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

/// How far along the meridian (mm of arc; dir +1 towards the apex, -1 towards the base) a galvo
/// line centred on the ring at arc length s, lying in the surface's tangent plane there, covers the
/// surface: up to where the surface leaves +-(focal_depth - kFocusAllowanceMm - x tan kTiltAllowanceDeg) of that plane, turns
/// by more than (max_incidence - kIncidenceAllowanceDeg), the line's half-length h/2 ends, or the
/// profile ends (the base or the apex: then the reach is the whole way there, and `ends` is set).
/// Measured on the profile polyline, each tangent the chord over +-max(5 mm, 2 bins).
struct Reach {
  double mm = 0;
  bool ends = false;
};
Reach focus_reach(const Profile& profile, double s, int dir, const SegmentParams& params);

/// What the focus layering leaves for the placement error of a ring: it plans with this much less
/// depth of focus (the model's standoff error, max 0.15 mm against the true surface in the demo),
/// less again x tan(kTiltAllowanceDeg) at x mm along the line (the tool axis' error against the
/// true normal, 0.1-0.3 deg on a clean model: 0.2 mm at the line's end), and this much less
/// incidence. (1 deg of tilt allowance raised the dome's overlap from 12 % to 36 % and did not
/// help where a model is truly off: at a rim with outliers it was 26 deg off, see DEVELOPERS.md.)
inline constexpr double kFocusAllowanceMm = 0.25;
inline constexpr double kTiltAllowanceDeg = 0.25;
inline constexpr double kIncidenceAllowanceDeg = 0.5;
/// The smallest ring the focus layering plans (mm of radius): a smaller one turns the head a full
/// revolution about the tool axis within a few centimetres of path, which no wrist follows smoothly
/// (the demo cell's rings of 2-4 mm radius at an ogive's tip were unreachable).
inline constexpr double kMinRingRadiusMm = 10.0;

/// Focus layering (issue 16). Rings at arc lengths c_0 < c_1 < ...: c_0 the highest ring whose
/// line reaches the base, each next one the highest whose line reaches back over the previous
/// ring's upward reach by params.seam_mm, until a ring's line reaches the apex (the apex cap is
/// then cleaned by a ring of small radius rather than left to a field that the tip's curvature
/// puts out of focus) or the next ring would be smaller than kMinRingRadiusMm (what is left of the
/// tip is then left to the coverage check). Layer k's band runs from the middle of its overlap with
/// ring k-1 to the middle of its overlap with ring k+1; ring_z / ring_r record where its ring goes.
/// Where the meridian bends so fast that even a ring at the previous reach leaves a gap (a crease),
/// the ring goes 1 mm further and the gap is left to the coverage check.
std::vector<Layer> focus_layers(const Profile& profile, const SegmentParams& params);

/// The layer holding height z (points below the first boundary go to layer 0, above the last to
/// the last layer). `layers` must be non-empty and contiguous.
int layer_of(const std::vector<Layer>& layers, double z);

/// Most layers segment() accepts (a smaller h would make a slice database no robot can run).
inline constexpr int kMaxLayers = 100000;

}  // namespace cleanpath
