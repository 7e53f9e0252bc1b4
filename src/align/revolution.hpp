#pragma once
// Internal to align/: the PCA of eqs. 5-7 and the surface-of-revolution fit behind AxisMode::automatic.
// Kept out of include/ because only align.cpp and the align tests use it.

#include <Eigen/Core>

#include <cstddef>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath::align_detail {

/// Principal component analysis of the positions (eqs. 5-7), in double.
struct Pca {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();     ///< Q̄_P, eq. 5
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();  ///< of C_P (eq. 6), descending, mm²
  Eigen::Matrix3d vectors = Eigen::Matrix3d::Identity();  ///< U_P (eq. 7): column k <-> eigenvalues[k]
};
/// Serial, fixed summation order (deterministic). Eigenvector signs are fixed so that each
/// vector's largest-magnitude component is positive.
Pca compute_pca(const std::vector<Eigen::Vector3d>& points);

/// Result of fitting a surface of revolution to points.
struct RevolutionFit {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< unit, oriented base -> apex
  Eigen::Vector3d origin = Eigen::Vector3d::Zero(); ///< on the axis, at the base rim's height
  double rms_mm = 0.0;          ///< RMS distance of the points to the fitted meridian polyline
  double trimmed_rms_mm = 0.0;  ///< the same over the best-fitting 95 % (robust to a few outliers)
  double mean_radius_mm = 0.0;  ///< mean distance of the points from the axis
  double base_to_max_radius = 0.0;  ///< radius at the base / largest radius (about 1 for a radome)
  double height = 0.0;          ///< extent along the axis, base rim to the far end
  std::size_t rim_points = 0;   ///< rim samples (lowest point per azimuth sector) used
  int iterations = 0;
};

struct RevolutionOptions {
  bool fix_direction = false;  ///< only the axis position is fitted
  /// The direction given is already base -> apex (otherwise the wider end is taken as the base).
  bool orientation_known = false;
  int max_iterations = 60;
};

/// Fits axis direction and position (Levenberg-Marquardt, variable projection: for every trial
/// axis the meridian profile rho(phi) is re-solved as a smoothed linear spline, so the cost is
/// the spread of the points about the best profile for that axis), starting from axis0 through
/// point0. Also uses the base rim's planarity (lowest point per azimuth sector), which fixes the
/// axis of a near-spherical part where the surface alone cannot. `points` should be centred near
/// the origin for conditioning. Deterministic (serial).
RevolutionFit fit_revolution(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& axis0,
                             const Eigen::Vector3d& point0, const RevolutionOptions& options = {});

}  // namespace cleanpath::align_detail
