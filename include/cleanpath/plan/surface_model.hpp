#pragma once
// The part's surface model (beyond the paper): one smooth description of the radome, built once
// from the filtered scan in the PART frame and shared by the planner and the verifier, so that both
// judge the plan against the part, not against noisy scan points.
//
// Model. A surface of revolution with the measured local deviation. In the meridian half-plane
// (rho = distance from the axis, z = height) the coordinates are turned by 45 deg:
//     t = (z - rho) / sqrt 2,   u = (z + rho) / sqrt 2.
// Along a radome's meridian from base to apex z never decreases and rho never increases, so t grows
// strictly and the profile is a graph u = f(t) with |df/dt| <= 1 everywhere, the vertical base wall
// (slope +1) and the flat apex (slope -1) included: it is fitted by least squares as a C1 curve
// (Catmull-Rom through knots every `profile_step_mm` of t, with a second-difference penalty and two
// passes of 3-robust-sigma trimming), so no special case is needed at the apex. The measured
// deviation from revolution e(theta, t) (the residual u - f(t), e.g. a part that is not perfectly
// revolved, or a slightly tilted fitted axis) is the median residual in cells of about `cell_mm` of
// surface (rows in t, each row split in azimuth by its circumference), interpolated bilinearly;
// cells with fewer than 8 points are filled by harmonic (Laplace) interpolation from the measured
// ones, so holes are bridged smoothly and a large unscanned area continues the measured shape. The
// model surface is u = g(theta, t) = f(t) + e(theta, t); the interior of the part (the solid the
// shell encloses, above the base plane) is u < g.
//
// Support map. A surface point is MEASURED when a scan point lies within max(bridge_gap_mm / 2,
// 3 x the median point spacing) of it: every point of a hole up to bridge_gap_mm across is within
// that distance of the hole's edge, so such holes are bridged (cleaned over the model); larger
// unscanned areas are not measured. The threshold scales with the scan's own spacing, so a dense scan
// reports no gaps its sparse version does not. Support also comes from points the preprocessing
// dropped that lie on the model after all (add_support): the statistical outlier removal thins the
// sparsest patches of a clean random scan (15 % of a 150 k-point radome, in clumps with 15-20 mm
// holes, measured), and without them the planner switched the laser off over 70 targets of a full
// scan and the verifier called 1 % of it unscanned.
//
// Where the scan stops short of the axis at the top (an apex cap no scanner station sees: its radius
// under 35 % of the part's largest), the profile
// continues along its end tangent to the axis: the model closes the part, and that cap is counted
// as unscanned area (an extrapolation: it is never measured).
// Limits: the part must be a radome-like shell in the part frame (align/frame.hpp): its meridian
// monotone (rho not increasing with z). A part that bulges (rho growing with z somewhere) is still
// fitted, but the fit RMS (`fit_rms_mm`) grows and is reported.
// Deterministic (serial fit; parallel loops write disjoint slots).
#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"
#include "cleanpath/preprocess/neighbours.hpp"

namespace cleanpath {

struct SurfaceModelParams {
  double bridge_gap_mm = 30;     ///< plan.bridge_gap_mm: scan holes up to this size are bridged
  double cell_mm = 0;            ///< deviation cells (0: from the point spacing, 8 x spacing in [16, 40] mm)
  double profile_step_mm = 0;    ///< profile knots along t (0: 2 x spacing in [3, 10] mm)
};

/// Model-area samples (SurfaceModel::sample): positions on the model, its outward normals, the
/// area each stands for (mm²) and whether the scan measured it.
struct SurfaceSamples {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;
  std::vector<float> area_mm2;
  std::vector<std::uint8_t> measured;
  double total_area_mm2 = 0, measured_area_mm2 = 0;
};

class SurfaceModel {
 public:
  /// Fits the model to the cloud (part frame); `index` is over that cloud. Throws Error when the
  /// cloud has fewer than 20 points or its meridian spans no height.
  SurfaceModel(const PointCloud& part_cloud, const NeighbourIndex& index, const SurfaceModelParams& params = {});
  ~SurfaceModel();

  struct Projection {
    Eigen::Vector3d point = Eigen::Vector3d::Zero();   ///< closest model point
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(); ///< outward unit normal there
    double signed_distance = 0;  ///< + outside the part, - inside (mm)
    bool within = true;          ///< the closest point is inside the model's range (not clamped to its rim or top end)
  };
  /// The closest point of the model surface to p (Newton on the meridian graph at p's azimuth).
  Projection project(const Eigen::Vector3d& p) const;
  /// Whether the surface point `on_surface` (e.g. Projection::point) was measured by the scan.
  bool measured(const Eigen::Vector3d& on_surface) const;
  /// Whether the surface under a projection was measured: its closest point inside the model's range
  /// (not clamped to the rim or the top end) and measured there.
  bool measured(const Projection& projection) const;
  /// Adds support evidence (part frame): of `points` (e.g. those the outlier removal dropped), the
  /// ones that lie on the model, within max(3 x fit RMS, 1 mm) of it and inside its range, count
  /// as scan points for measured(). Returns how many were taken. Replaces an earlier call's points.
  std::size_t add_support(const std::vector<Eigen::Vector3f>& points);
  /// p inside the solid of the part: below the model graph and above the base plane.
  bool inside(const Eigen::Vector3d& p) const;

  /// Samples spread uniformly by area (rows every `spacing_mm` of meridian arc, each split by its
  /// circumference), with normals, areas and the support map. Deterministic.
  SurfaceSamples sample(double spacing_mm) const;

  double fit_rms_mm() const { return fit_rms_; }      ///< RMS distance of the scan's inliers from the model
  double spacing_mm() const { return spacing_; }      ///< median point spacing of the scan
  double gap_threshold_mm() const { return gap_mm_; } ///< support-map distance (file comment)
  double base_z() const { return base_z_; }           ///< the base plane (lowest inlier height)
  double top_z() const;                               ///< height of the model's top end
  /// Profile radius at height z (the revolved part, no deviation); NaN outside the model's range.
  double radius_at(double z) const;

 private:
  double f(double t) const;        // profile u = f(t)
  double f_data(double t) const;   // the fitted profile (f is f_data, continued to the axis past the data)
  double df(double t) const;
  double e(double theta, double t) const;  // deviation
  double g(double theta, double t) const { return f(t) + e(theta, t); }
  Eigen::Vector3d point_at(double theta, double t) const;
  Eigen::Vector3d normal_at(double theta, double t) const;

  const NeighbourIndex& index_;
  std::unique_ptr<NeighbourIndex> support_;  // add_support's points
  double spacing_ = 1, gap_mm_ = 15, fit_rms_ = 0, base_z_ = 0;
  double t0_ = 0, h_ = 5;          // knots t0 + k h
  std::vector<double> knots_;      // f at the knots
  double t_lo_ = 0, t_hi_ = 0;     // the model's range of t
  double t_data_hi_ = 0, slope_hi_ = 0;  // the scan's top end, and the end tangent the profile continues on
  double row_dt_ = 10;             // deviation rows
  std::vector<std::vector<double>> dev_;  // per row, per azimuth cell
};

}  // namespace cleanpath
