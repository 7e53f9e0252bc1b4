#pragma once
// Alignment (paper 2.1.3, eqs. 5-11): from a filtered scan to the part frame (align/frame.hpp):
// +z along the radome's symmetry axis from base to apex, origin on the axis at the base plane,
// x the azimuth zero.
//
// Methods (AlignParams::mode):
//  - paper: the paper's PCA frame, eqs. 5-11: centroid, covariance, eigen-decomposition,
//    X = 1st principal component, Y = 2nd, Z = X x Y, origin at the centroid, then the Z check
//    m = |z_max| - |z_min| (eq. 10). Deviation: the Z correction is a proper rotation (180 deg about
//    X), not the paper's mirror R1 = diag(1, 1, -1) (eq. 11), which no robot pose can represent.
//  - automatic (default, beyond the paper): the axis is the PCA eigenvector whose eigenvalue stands
//    apart from the other two (a surface of revolution has two equal eigenvalues; for a squat
//    radome that is the 3rd component, for an elongated one the 1st), then axis direction and
//    position are refined by fitting a surface of revolution (least squares of the distance to a
//    fitted meridian profile, plus planarity of the base rim), which also removes the bias PCA gets
//    from scans with one side missing. +z points from the wide open base to the apex.
//    Rim step (beyond the paper and the surface fit): a sphere-like cap (a hemisphere, a
//    wok) fits every axis through its centre, so the surface cannot decide. When the surface fit
//    leaves the tilt undetermined to more than 0.1 deg (Gauss-Newton deviation, from the cost's
//    curvature over axis directions with the position free) or a sphere fits the points within
//    1.25 x the best revolved RMS, the axis comes from the rim instead: boundary points (the
//    neighbourhood, projected onto the tangent plane, leaves a gap > 150 deg), planar circles among
//    them by RANSAC, and for each circle (covering >= 60 deg of arc) a revolution fit with the
//    circle's points, then the lower envelope of the points along its arc, as the rim (the axis
//    perpendicular to the rim plane; apex on the side of the rim plane where the surface is). A
//    candidate must fit the surface within 25 % of the best RMS and have its wide end at the base
//    (a real dome 2-3 mm off a surface of revolution, the wok scaled to 1.3 m, fits a 54 deg tilted
//    axis 20 % better than its rim axis: 10 % rejected the rim).
//    A scan from one side has two planar circles on a sphere, the rim and the visibility edge (a
//    scanner at any distance, incidence < 90 deg, sees a cap smaller than a hemisphere about the
//    view): the rim is the circle nearest a great circle (its plane nearest the fitted sphere's
//    centre; a radome's base is its widest section, so a spherical radome is at most a
//    hemisphere). Measured (900 mm, 0.3 mm noise, one side): hemispheres <= 0.33 deg over 30
//    poses (<= 0.7 deg with holes and 1 % outliers after preprocessing), the real wok scan 0.3 deg
//    off +z (the surface alone: ~135 deg and 9 deg).
//  - x, y, z, given: a known axis direction (sign still chosen base -> apex); its position is fitted.
// Limits: the rim step assumes the scan shows a good part of the rim (>= 60 deg of a planar circle);
// a cap flatter than the scanner's visibility cap seen from the side would show a visibility edge
// nearer a great circle than its rim and be mis-aligned. Input must be in mm and contain at least
// kMinAlignPoints points spanning a volume (not all coincident, collinear or planar). Non-revolved input (the fit RMS relative to the mean
// radius above max_revolution_rms_ratio) is rejected in automatic mode. Deterministic: the result
// depends only on the point positions and their order, not on the thread count.

#include <Eigen/Core>

#include <cstddef>
#include <optional>
#include <string>

#include "cleanpath/align/frame.hpp"
#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath {

enum class AxisMode { automatic, paper, x, y, z, given };

/// Fewest points align() accepts (a profile fit needs a few points per meridian bin).
inline constexpr std::size_t kMinAlignPoints = 100;

struct AlignParams {
  AxisMode mode = AxisMode::automatic;
  Eigen::Vector3d given_axis = Eigen::Vector3d::UnitZ();  ///< for AxisMode::given (any length > 0)
  /// Azimuth zero: a direction in the scan frame, projected onto the plane perpendicular to the
  /// axis; unset = scan X, or scan Y when scan X lies within 1 deg of the axis. An explicit
  /// reference within 1 deg of the axis is an Error.
  std::optional<Eigen::Vector3d> azimuth_ref;
  /// Automatic mode rejects input whose surface-of-revolution fit RMS exceeds this fraction of the
  /// mean radius. 0.01 = 1 %: a 900 mm radome scanned with 0.3 mm noise fits to ~0.07 % and even
  /// a coarse 1 cm-lattice real scan to well under 1 %, while a curved panel or a box is off by
  /// several percent. Ignored when the axis is given (x, y, z, given) and in paper mode.
  double max_revolution_rms_ratio = 0.01;
};

/// "auto" | "paper" | "x" | "y" | "z" | "ax,ay,az" (a direction, need not be unit). Throws Error
/// for anything else (e.g. a zero vector). Other fields are taken from `base`.
AlignParams parse_axis_spec(const std::string& spec, AlignParams base = {});
/// "x,y,z" -> a vector (for --azimuth-ref); throws Error naming `what` on bad text or a zero vector.
Eigen::Vector3d parse_direction(const std::string& text, const std::string& what);
std::string axis_mode_name(AxisMode mode);  ///< "auto", "paper", "x", "y", "z", "given"

/// Finds the part frame of `cloud` (positions in mm). Throws Error on degenerate input (too few
/// points, all coincident, collinear, planar), on non-revolved input in automatic mode, and when
/// the azimuth reference is parallel to the axis (within 1 deg).
Frame align(const PointCloud& cloud, const AlignParams& params = {});

/// The cloud expressed in the part frame (positions and normals transformed; faces kept).
PointCloud to_part_frame(const PointCloud& cloud, const Frame& frame);

/// align.json: 4x4 scan->part (row major), axis and origin in the scan frame, eigenvalues,
/// method, fit RMS, height (pretty JSON, stable key order, ends with a newline).
std::string frame_to_json(const Frame& frame);

}  // namespace cleanpath
