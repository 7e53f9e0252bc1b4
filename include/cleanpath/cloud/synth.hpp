#pragma once
// The scanner simulator: synthetic radome scans with known ground truth. It is both the demo input
// and the test oracle of every later stage (true surface, true axis, true pose).
//
// Shape frame: the axis of revolution is +z, the open base circle (radius D/2) lies in z = 0 and
// the apex is at z = length. The scan is written in the file frame: p_file = pose * p_shape.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath {

enum class RadomeShapeKind { tangent_ogive, von_karman, ellipsoid, paraboloid, blunted_cone };
/// "ogive" / "tangent-ogive", "von-karman" / "haack", "ellipsoid", "paraboloid", "blunted-cone".
RadomeShapeKind parse_shape(const std::string& name);
std::string shape_name(RadomeShapeKind kind);

/// An analytic surface of revolution r(z), 0 <= z <= length, r(0) = diameter/2, r(length) = 0
/// (the blunted cone ends in a spherical cap of nose_radius_mm tangent to the cone).
struct RadomeShape {
  RadomeShapeKind kind = RadomeShapeKind::tangent_ogive;
  double length_mm = 1200.0;
  double diameter_mm = 900.0;
  double nose_radius_mm = 0.0;  ///< blunted cone only; 0 = 0.15 * diameter

  /// Throws Error when the parameters do not describe a valid shape (e.g. ogive shorter than its radius).
  void validate() const;
  /// Profile radius at height z (mm), 0 outside [0, length].
  double radius_at(double z) const;
  /// Outward unit normal of the surface at the surface point p (shape frame).
  Eigen::Vector3d normal_at(const Eigen::Vector3d& p) const;
  /// Unsigned distance from any point p (shape frame) to the surface (numerically, <= 1e-6 mm error).
  double distance_to_surface(const Eigen::Vector3d& p) const;
  /// Closest point on the surface to p (shape frame).
  Eigen::Vector3d closest_point(const Eigen::Vector3d& p) const;
  /// Lateral surface area (mm²).
  double area_mm2() const;
};

/// The simulated scan, in order: `points` area-uniform surface samples (exact analytic r(z),
/// computed in double); with views = K > 0 a sample is kept when one of K stations sees it (evenly
/// in azimuth, 1.5 max(L, D) from the axis, heights L (j + 1/2) / K, incidence <= 80 deg; convex
/// shapes need no ray casting; the cap around a smooth apex faces away from every station and is
/// never seen); then the hole discs (Euclidean radius around area-uniform centres) are removed; then
/// noise moves the rest along the true normal. Outliers: round(outliers * points), 70 % uniform in
/// the bounding box enlarged by 20 %, 30 % in clusters of 12 "flying pixels" 10..150 mm along a
/// station's ray that grazes the silhouette. Stand (not occluded): round(stand_fraction * points) on an
/// annular plate 10 mm under the rim (0.85 R .. 1.15 R) and four legs (radius 0.03 D, 0.4 L long).
/// Hollow shell (inner_wall_mm = w > 0): the inside and the rim face are scanned too. The inner
/// skin is the shape offset inward along its normal by w (p - w n), cut at the base plane z = 0
/// and where it reaches the axis (a pointed tip); its samples are area-uniform at the outer skin's
/// density, with normals pointing into the cavity (-n, towards the axis). The rim face is the
/// annulus at z = 0 between the inner skin's base radius and R, normal -z. Both are kept whole
/// whatever `views` (a hand-held scanner reaches inside through the open base: the simple choice,
/// no occlusion), get the same noise along their normals, and no holes (holes are on the outer
/// skin only). Valid while w is below the smallest radius of curvature of the profile and below R.
/// flip: the part lies apex down: a 180 deg turn about x is applied before the pose (truth.pose is
/// the whole shape -> file transform, the flip included).
/// Fixture (fixture_mm = H > 0): a mounting ring and a table under the rim, see SynthParams::fixture_mm.
/// Cloud order: outer surface points, inner skin, rim face, outliers (normal 0, 0, 0), stand points
/// (the stand's, then the fixture's).
struct SynthParams {
  RadomeShape shape;
  std::size_t points = 200000;      ///< points on the surface before defects (area-uniform)
  int views = 0;                    ///< 0 = uniform over the whole surface; K > 0 = K scanner stations with occlusion
  double noise_mm = 0.0;            ///< Gaussian sigma along the normal
  double outliers = 0.0;            ///< fraction of `points` added as outliers (box + flying-pixel clusters)
  int holes = 0;                    ///< missing discs
  double hole_radius_mm = 40.0;
  bool stand = false;               ///< add points of a base stand under the part
  /// Stand points as a fraction of `points` (0.05: sparser than the part, 0.3: about the part's
  /// density per mm², as a scanner sees a stand beside the part); in (0, 2].
  double stand_fraction = 0.05;
  /// > 0: the part stands on a mounting ring this tall (mm) on a table, as radomes are scanned in a
  /// shop (issue 26): the ring's outer wall (radius 1.04 R, z in [-fixture_mm, 0]), its top face
  /// beside the rim (R .. 1.04 R at z = 0) and the table (z = -fixture_mm, 1.04 R .. 1.6 R), all at
  /// the part's point density per mm², label 2 (stand); with stations, only what one of them sees
  /// (incidence <= 80 deg, the part's shadow not cast).
  double fixture_mm = 0.0;
  std::string pose = "identity";    ///< identity | random | "rx,ry,rz,tx,ty,tz" (deg, mm)
  std::uint64_t seed = 1;
  double inner_wall_mm = 0.0;       ///< > 0: hollow shell of this wall, inner skin and rim face scanned too
  bool flip = false;                ///< apex down (180 deg about x before the pose)
};

/// Area-uniform samples of the TRUE surface (shape frame): rows every ~step_mm of meridian arc, each
/// split by its circumference, with the outward normals and the area each stands for (they sum to
/// the lateral area). The oracle the coverage tests and the demo apply the footprint model to.
struct ShapeSamples {
  std::vector<Eigen::Vector3d> positions, normals;
  std::vector<double> area_mm2;
};
/// Throws Error for step_mm <= 0 or an invalid shape.
ShapeSamples sample_shape(const RadomeShape& shape, double step_mm);

/// What the simulator knows: written as OUT.truth.json.
struct SynthTruth {
  RadomeShape shape;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< shape frame -> file frame
  std::size_t surface_points = 0;   ///< points on the surface (after holes, before noise)
  std::size_t outlier_points = 0;
  std::size_t stand_points = 0;
  std::size_t hole_removed = 0;
  std::size_t occluded_removed = 0;
  double inner_wall_mm = 0.0;       ///< 0: a single sheet
  std::size_t inner_points = 0;     ///< points on the inner skin (label 3)
  std::size_t rim_points = 0;       ///< points on the rim face (label 3)
  double inner_base_radius_mm = 0;  ///< the inner skin's radius at z = 0 (the rim face's inner edge)
  bool flip = false;
  std::uint64_t seed = 1;
  std::vector<Eigen::Vector3d> hole_centres;  ///< shape frame; surface points within hole_radius_mm were removed
  std::vector<Eigen::Vector3d> stations;      ///< shape frame; scanner stations (empty when views = 0)
};

struct SynthResult {
  PointCloud cloud;  ///< file frame, with normals of the true surface for surface points
  SynthTruth truth;
  /// Per point: 0 (outer) surface, 1 outlier, 2 stand, 3 inner skin or rim face (so tests know
  /// which is which).
  std::vector<std::uint8_t> label;
};

/// Deterministic: same params, same output bytes, whatever the thread count. Throws Error for bad
/// params (sizes <= 0, fractions outside [0, 1), views < 0, more than 100 M points, bad pose).
SynthResult synth_radome(const SynthParams& params);

/// The pose a SynthParams::pose string means (shape frame -> file frame): "identity", "random"
/// (rotation uniform on SO(3), translation uniform in +-2000 mm per axis, from `seed`) or
/// "rx,ry,rz,tx,ty,tz" (degrees, mm; R = Rz * Ry * Rx). Throws Error for anything else.
Eigen::Isometry3d synth_pose(const std::string& pose, std::uint64_t seed);

/// The truth as JSON text (pretty, stable key order).
std::string truth_to_json(const SynthTruth& truth, const SynthParams& params);
/// Reads a truth file written by truth_to_json (throws Error naming the file on bad content).
SynthTruth read_truth(const std::filesystem::path& path);

}  // namespace cleanpath
