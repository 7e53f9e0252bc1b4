#pragma once
// The part frame found by alignment (paper 2.1.3): +z along the radome's symmetry axis from base to
// apex, origin on the axis at the base plane, x the azimuth zero (scan X, or align.azimuth_ref,
// projected onto the plane perpendicular to the axis).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>

namespace cleanpath {

struct Frame {
  Eigen::Isometry3d scan_to_part = Eigen::Isometry3d::Identity();  ///< p_part = scan_to_part * p_scan
  Eigen::Vector3d axis_scan = Eigen::Vector3d::UnitZ();    ///< unit axis direction (base -> apex), scan frame
  Eigen::Vector3d origin_scan = Eigen::Vector3d::Zero();   ///< a point on the axis at the base, scan frame
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();   ///< PCA eigenvalues (mm², descending)
  std::string method;                                       ///< "auto", "paper", "x", "given", ...
  double fit_rms_mm = 0.0;        ///< RMS of the surface-of-revolution fit (radial residual)
  double height_mm = 0.0;         ///< extent along the axis (base to apex)
};

}  // namespace cleanpath
