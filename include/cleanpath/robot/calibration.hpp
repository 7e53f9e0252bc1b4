#pragma once
// Scan-to-robot calibration (paper 2.3.1, eq. 12, and section 3): the homogeneous transform
// M = [R t; 0 1] taking a point of the scan (cloud) frame into the robot base frame, estimated from
// point pairs: the same physical point picked in the cloud and touched with the robot's TCP (the
// paper used 10 pairs). Units mm.
//
// Method: least-squares rigid transform (Kabsch 1976 / Umeyama 1991 without scale): centre both
// point sets, SVD of the 3x3 cross-covariance H = sum (r_i - r̄)(c_i - c̄)^T = U S V^T, R = U D V^T
// with D = diag(1, 1, det(U V^T)) so det R = +1 (a reflection is never returned), t = r̄ - R c̄.
// The -1 of D goes on the singular vector of the SMALLEST singular value (Umeyama's Lemma: that is
// the cheapest sign to give up); on nearly coplanar pairs det(H) < 0 is common and the same -1 on
// another axis still gives det R = +1 but a rotation ~180 degrees off (tested).
// This minimises sum |R c_i + t - r_i|^2 over all rotations; the paper does not say how it computed
// its M, so this is our choice, and it is the standard one.
//
// Quality (issue 14): check_calibration() decides whether a calibration is fit for use (RMS within
// a limit, no flagged pair off by more than it) and, when not, names the likely cause from three more fits of the same
// pairs: the similarity with scale (Umeyama 1991: a scale near 1000, 0.001 or 25.4 is a unit
// mix-up), the best improper fit (a reflection fitting far better is a mirrored frame), and
// leave-one-out refits (a pair whose removal makes the rest fit is mistyped or mis-picked).
//
// Degenerate input is an Error naming the file and line: fewer than 3 pairs, two pairs with the same
// cloud or robot point (within kDuplicateMm), or all cloud (or robot) points on one line (the
// rotation about that line would be undetermined). Limits: no outlier rejection (outliers are only
// flagged, see Calibration::flagged); the input is in mm (`calibrate --units` scales the scan side
// before the fit; a unit mix-up is diagnosed, not corrected).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace cleanpath {

struct PointPair {
  Eigen::Vector3d cloud = Eigen::Vector3d::Zero();  ///< point in the scan frame (mm)
  Eigen::Vector3d robot = Eigen::Vector3d::Zero();  ///< the same point in the robot base frame (mm)
  std::uint64_t line = 0;  ///< 1-based line in the CSV it came from (0: not from a file)
};

/// Two points closer than this are the same point (a pair entered twice).
inline constexpr double kDuplicateMm = 0.01;
/// Points whose RMS distance from their best-fit line is below this fraction of their RMS spread
/// along it count as collinear.
inline constexpr double kCollinearRatio = 1e-3;
/// Residuals below this never get flagged (they are measurement-noise free data's rounding).
inline constexpr double kFlagFloorMm = 1e-3;
/// Largest |coordinate| (mm) a point pair or a calibration translation may have: 1 km, far beyond
/// any robot cell, and far below where the fit's sums of squares lose their precision or overflow
/// (a mistyped 1e170 once gave an infinite RMS).
inline constexpr double kMaxCoordinateMm = 1e6;

/// Reads `cloud_x,cloud_y,cloud_z,robot_x,robot_y,robot_z` rows (mm). Fields are separated by
/// commas, semicolons, spaces or tabs; blank lines and lines starting with '#' are skipped; the
/// first other line may be a header (no field a number). Every data row must hold exactly 6 finite
/// numbers. Throws Error naming the file and line. Does not check the count or geometry (see
/// calibrate()).
std::vector<PointPair> read_point_pairs(const std::filesystem::path& csv);

struct Calibration {
  Eigen::Isometry3d scan_to_robot = Eigen::Isometry3d::Identity();  ///< M of eq. 12
  double rms_mm = 0;                 ///< sqrt(mean |M c_i - r_i|^2)
  std::vector<double> residuals_mm;  ///< |M c_i - r_i| per pair, input order
  /// 0-based indices of the pairs whose residual exceeds 3x the median residual (and kFlagFloorMm):
  /// likely a mis-picked point. They are still used in the fit.
  std::vector<int> flagged;
  std::vector<std::uint64_t> lines;  ///< source line per pair (0 when unknown)
  double median_mm = 0;              ///< median residual
  double max_mm = 0;                 ///< largest residual
  std::string scan_units = "mm";     ///< unit the pairs' scan columns were given in (scaled to mm)
};

/// The least-squares rigid transform from the cloud points to the robot points (see file comment).
/// `origin` names the source in errors (the CSV path). Throws Error for degenerate input.
Calibration calibrate(const std::vector<PointPair>& pairs, const std::string& origin = "");

/// Default of `calibrate --max-rms`: a calibration fitting its pairs worse than this is refused.
/// The depth of focus is +-2 mm (paper Table 1) and the calibration error adds to the scan's and the
/// robot's: 0.5 mm RMS leaves most of that budget to them.
inline constexpr double kDefaultMaxRmsMm = 0.5;

/// Why a calibration should not be used, with the likely cause (see check_calibration()).
struct CalibrationCheck {
  bool ok = true;           ///< RMS <= the limit and no flagged pair's residual above it
  std::string problem;      ///< when not ok: what is wrong and the likely cause, one sentence
  double similarity_scale = 1;       ///< s of the best similarity r ~ s R c + t (Umeyama with scale)
  double similarity_rms_mm = 0;      ///< RMS of that fit
  double reflection_rms_mm = 0;      ///< RMS of the best improper fit (det -1: a mirror)
};

/// Accepts `calibration` (of `pairs`, as calibrate() returned it) when its RMS is at most
/// `max_rms_mm` and no flagged pair (3x the median) has a residual above `max_rms_mm` either (a pair
/// standing out at 0.1 mm is noise, not a mis-pick). Otherwise names the likely cause; for an RMS
/// above the limit the first that applies of:
/// (a) units: the similarity fit's scale within 2 % of 1000, 0.001, 25.4 or 1/25.4 and that fit's RMS
///     below 1/5 of the rigid one: "robot side looks like metres (best-fit scale 0.001)" etc.;
/// (b) a mirror: the best improper fit's RMS below 1/5 of the rigid one and below 1 % of the RMS
///     spread of the scan points: "the scan frame looks mirrored (a reflection fits with RMS x mm)";
/// (c) bad pairs: up to 3 pairs removed one by one (worst residual first, at least 4 pairs kept)
///     until the rest fit within the limit, each named with its line and its distance from the
///     fit of the others: "pair 4 (line 5) is 29.8 mm off: mistyped or mis-picked?"; if that does
///     not make the rest fit, the worst residuals and the median.
/// Within the limit but with a flagged pair above it: those pairs, by line and residual.
CalibrationCheck check_calibration(const std::vector<PointPair>& pairs, const Calibration& calibration,
                                   double max_rms_mm = kDefaultMaxRmsMm);

/// The calibration as YAML: `scan_to_robot` (the 4x4 M, one row-major list per row, shortest
/// round-trip numbers), `rms_mm`, `max_residual_mm`, `median_mm`, `pairs`, `scan_units`,
/// `residuals_mm`, `flagged_pairs` (1-based pair numbers) and `lines`. read_calibration() reads the
/// matrix back to within 1e-15 (it re-applies the nearest-rotation step to the parsed numbers).
std::string calibration_to_yaml(const Calibration& calibration);

/// A calib.yaml as read back: the matrix and the quality it recorded (absent in files written by
/// hand or by cleanpath before issue 14: then unset, and nothing is checked against it).
struct CalibrationFile {
  Eigen::Isometry3d scan_to_robot = Eigen::Isometry3d::Identity();
  std::optional<double> rms_mm;           ///< `rms_mm`
  std::optional<double> max_residual_mm;  ///< `max_residual_mm`
  std::optional<std::uint64_t> pairs;     ///< `pairs`
};

/// Reads a calibration YAML: the `scan_to_robot` matrix (4 lists of 4 numbers, or one list of 16,
/// row-major), validated by parse_matrix4(), and the optional `rms_mm`, `max_residual_mm` (finite,
/// >= 0) and `pairs` (an integer >= 3). Other keys are ignored. Throws Error naming the file.
CalibrationFile read_calibration_file(const std::filesystem::path& yaml);
/// read_calibration_file(yaml).scan_to_robot.
Eigen::Isometry3d read_calibration(const std::filesystem::path& yaml);

/// Builds M from 16 row-major numbers. Validates: all finite, bottom row 0 0 0 1 (within 1e-9),
/// rotation orthonormal within kOrthonormalTolerance (max |R^T R - I|) and det R > 0. The accepted
/// rotation is then replaced by its nearest rotation (SVD): a matrix printed to 6 digits, like the
/// paper's, is accepted and made exact. Throws Error naming `origin`.
Eigen::Isometry3d parse_matrix4(const std::vector<double>& row_major16, const std::string& origin);

/// Largest |R^T R - I| entry parse_matrix4 accepts: 6 significant digits give about 1e-6; 1e-4 is
/// about 0.006 degrees, 0.2 mm at a 2 m lever.
inline constexpr double kOrthonormalTolerance = 1e-4;

/// The rotation nearest to `m` in the Frobenius norm: U D V^T of its SVD with D = diag(1, 1, +-1),
/// the sign on the smallest singular value's column so that det = +1.
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m);

}  // namespace cleanpath
