// Scan-to-robot calibration (paper 2.3.1 eq. 12, section 3): recovering the paper's published M
// from ten pairs, exactly without noise and within the noise bound with it; outlier flags;
// degenerate input errors naming file and line; YAML round trip; the `calibrate` command.
#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/random.hpp"
#include "cleanpath/robot/calibration.hpp"
#include "support/test_support.hpp"

namespace cleanpath::test {
namespace {

constexpr double kPi = std::numbers::pi;

// The matrix printed in the paper (section 3), to 6 significant digits.
const std::vector<double> kPaper = {-0.999999,   0.00101104,  0.000331104, 2499.81,     //
                                    -0.00101122, -1,          0.000034034, -0.0950298,  //
                                    0.000331193, 0.000033379, 1,           25.4204,     //
                                    0,           0,           0,           1};

// Ground truth: the paper's rotation is not exactly orthonormal (6 digits), so the truth is its
// nearest rotation (U V^T of its SVD, computed here independently of the library) and its t.
Eigen::Isometry3d paper_truth() {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = kPaper[static_cast<std::size_t>(4 * i + j)];
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.linear() = svd.matrixU() * svd.matrixV().transpose();
  m.translation() = Eigen::Vector3d(kPaper[3], kPaper[7], kPaper[11]);
  return m;
}

// Ten points a radome-sized part offers for picking: a dome of radius 600 mm around the scan
// origin, at different heights and azimuths.
std::vector<Eigen::Vector3d> cloud_points() {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < 10; ++i) {
    const double az = 2 * kPi * i / 10.0 + 0.3 * (i % 3);
    const double el = (10 + 8 * i) * kPi / 180.0;
    p.emplace_back(600 * std::cos(el) * std::cos(az), 600 * std::cos(el) * std::sin(az), 600 * std::sin(el));
  }
  return p;
}

// Pairs robot = M cloud + e_i with |e_i| <= noise_mm (random direction and length).
std::vector<PointPair> make_pairs(const Eigen::Isometry3d& m, double noise_mm, std::uint64_t seed = 7) {
  std::vector<PointPair> pairs;
  std::uint64_t line = 2;
  for (const auto& c : cloud_points()) {
    Eigen::Vector3d e;
    do {
      for (int k = 0; k < 3; ++k) e[k] = 2 * unit_double(splitmix64(seed++)) - 1;
    } while (e.norm() > 1 || e.norm() < 1e-3);
    const double len = noise_mm * unit_double(splitmix64(seed++));
    pairs.push_back({c, m * c + len * e.normalized(), line++});
  }
  return pairs;
}

double angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / kPi;
}

std::string csv_of(const std::vector<PointPair>& pairs) {
  std::string s = "cloud_x,cloud_y,cloud_z,robot_x,robot_y,robot_z\n";
  char buf[256];
  for (const auto& p : pairs) {
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", p.cloud.x(), p.cloud.y(), p.cloud.z(),
                  p.robot.x(), p.robot.y(), p.robot.z());
    s += buf;
  }
  return s;
}

TEST(Calibration, PaperMatrixTruthIsARotationCloseToThePrint) {
  const Eigen::Isometry3d m = paper_truth();
  EXPECT_LT((m.linear().transpose() * m.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_NEAR(m.linear().determinant(), 1.0, 1e-14);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(m.linear()(i, j), kPaper[static_cast<std::size_t>(4 * i + j)], 2e-6);
}

TEST(Calibration, RecoversThePaperMatrixExactlyWithoutNoise) {
  const Eigen::Isometry3d truth = paper_truth();
  const Calibration c = calibrate(make_pairs(truth, 0.0));
  EXPECT_LT((c.scan_to_robot.matrix() - truth.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(c.rms_mm, 1e-9);
  EXPECT_TRUE(c.flagged.empty());  // rounding-level residuals are never flagged
  EXPECT_EQ(c.residuals_mm.size(), 10u);
}

// With |noise| <= 0.05 mm per pair the fit maps the centroid of the cloud points exactly onto the
// centroid of the noisy robot points, whose error is a mean of vectors each <= 0.05 mm: the
// transform is right within 0.05 mm there; the rotation error is of order noise / extent.
TEST(Calibration, RecoversThePaperMatrixWithinTheNoise) {
  const Eigen::Isometry3d truth = paper_truth();
  for (std::uint64_t seed : {7u, 99u, 12345u}) {
    SCOPED_TRACE(seed);
    const auto pairs = make_pairs(truth, 0.05, seed);
    const Calibration c = calibrate(pairs);
    EXPECT_LT(angle_deg(c.scan_to_robot.linear(), truth.linear()), 0.01);
    EXPECT_LT((c.scan_to_robot.translation() - truth.translation()).norm(), 0.05);
    for (const auto& p : pairs) EXPECT_LT((c.scan_to_robot * p.cloud - truth * p.cloud).norm(), 0.05);
    EXPECT_LT(c.rms_mm, 0.05);
    EXPECT_NEAR(c.scan_to_robot.linear().determinant(), 1.0, 1e-12);
  }
}

TEST(Calibration, FlagsAMisPickedPair) {
  auto pairs = make_pairs(paper_truth(), 0.05);
  pairs[6].robot += Eigen::Vector3d(6, -4, 3);  // a point picked 8 mm off
  const Calibration c = calibrate(pairs);
  EXPECT_EQ(c.flagged, std::vector<int>{6});
  EXPECT_GT(c.residuals_mm[6], 3 * c.median_mm);
}

TEST(Calibration, ReflectionIsNeverReturned) {
  // Robot points a mirror image of the cloud: the best rotation, never det -1.
  auto pairs = make_pairs(Eigen::Isometry3d::Identity(), 0.0);
  for (auto& p : pairs) p.robot.x() = -p.robot.x();
  const Calibration c = calibrate(pairs);
  EXPECT_NEAR(c.scan_to_robot.linear().determinant(), 1.0, 1e-12);
  EXPECT_GT(c.rms_mm, 10.0);
}

// ---- Kabsch's det correction (D = diag(1, 1, det(U V^T))) on nearly coplanar pairs ----
//
// Six points within 0.5 mm of a plane, as an integrator picks them on a flat fixture. The robot
// side errs along the plane's normal (touch-up probing errs most along the surface normal) by
// -2 z_i, mirroring each point's offset from the plane, plus 0.05 mm in any direction: then
// det(H) < 0, so the D correction decides the answer. Put on the smallest singular value (the
// normal) it gives the true rotation within a first-order bound from the errors; put on either
// other axis it also gives det R = +1, but a rotation ~180 degrees off.
struct CoplanarCase {
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  std::vector<PointPair> pairs;
  double max_error_mm = 0;  ///< largest |robot_i - truth * cloud_i|
};

CoplanarCase coplanar_case(std::uint64_t seed, double offset_scale = 1.0) {
  CoplanarCase k;
  k.truth.linear() = Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  k.truth.translation() = Eigen::Vector3d(1850, -320, 410);
  // A tilted plane through the fixture: in-plane axes u, v, normal w.
  const Eigen::Matrix3d plane = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  const double z[6] = {0.3, -0.4, 0.5, -0.2, 0.1, -0.5};
  for (int i = 0; i < 6; ++i) {
    const double a = 2 * kPi * i / 6 + 0.2 * (i % 2);
    const double r = 400 + 60 * (i % 3);
    const double zi = offset_scale * z[i];
    const Eigen::Vector3d local(r * std::cos(a), r * std::sin(a), zi);
    const Eigen::Vector3d c = plane * local + Eigen::Vector3d(40, -25, 900);
    Eigen::Vector3d e;
    for (int d = 0; d < 3; ++d) e[d] = 0.05 / std::sqrt(3.0) * (2 * unit_double(splitmix64(seed++)) - 1);
    const Eigen::Vector3d err = k.truth.linear() * (plane * Eigen::Vector3d(0, 0, -2 * zi)) + e;
    k.pairs.push_back({c, k.truth * c + err, static_cast<std::uint64_t>(i + 2)});
    k.max_error_mm = std::max(k.max_error_mm, err.norm());
  }
  return k;
}

// H = sum (r - r̄)(c - c̄)^T, computed here independently of the library.
Eigen::Matrix3d cross_covariance(const std::vector<PointPair>& pairs) {
  Eigen::Vector3d cm = Eigen::Vector3d::Zero(), rm = Eigen::Vector3d::Zero();
  for (const auto& p : pairs) {
    cm += p.cloud;
    rm += p.robot;
  }
  cm /= static_cast<double>(pairs.size());
  rm /= static_cast<double>(pairs.size());
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (const auto& p : pairs) h += (p.robot - rm) * (p.cloud - cm).transpose();
  return h;
}

// First-order bound on the rotation error of a least-squares rigid fit with errors |e_i| <= e_max:
// dtheta = J^-1 sum c_i x e_i (c_i centred, J = sum |c_i|^2 I - c_i c_i^T), so
// |dtheta| <= e_max sum |c_i| / lambda_min(J) (the translation takes the mean error, which adds
// nothing to sum c_i x e_i). The second-order terms are of relative size e / lever ~ 3e-3: 10 % on
// top covers them.
double rotation_bound_deg(const std::vector<PointPair>& pairs, double e_max) {
  Eigen::Vector3d cm = Eigen::Vector3d::Zero();
  for (const auto& p : pairs) cm += p.cloud;
  cm /= static_cast<double>(pairs.size());
  Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
  double lever = 0;
  for (const auto& p : pairs) {
    const Eigen::Vector3d c = p.cloud - cm;
    j += c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose();
    lever += c.norm();
  }
  const double lambda_min = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(j).eigenvalues()(0);
  return 1.1 * e_max * lever / lambda_min * 180 / kPi;
}

TEST(CalibrationKabsch, NearlyCoplanarPairsWithNegativeDetHGiveTheTrueRotation) {
  const CoplanarCase k = coplanar_case(3);
  const Eigen::Matrix3d h = cross_covariance(k.pairs);
  ASSERT_LT(h.determinant(), 0) << "the case must exercise the det(H) < 0 correction";
  const double tol_deg = rotation_bound_deg(k.pairs, k.max_error_mm);
  ASSERT_LT(tol_deg, 0.5);  // the bound is tight enough to tell a right answer from a wrong one
  const Calibration c = calibrate(k.pairs);
  EXPECT_NEAR(c.scan_to_robot.linear().determinant(), 1.0, 1e-12);
  EXPECT_LT(angle_deg(c.scan_to_robot.linear(), k.truth.linear()), tol_deg) << "bound " << tol_deg << " deg";
  for (const auto& p : k.pairs) EXPECT_LT((c.scan_to_robot * p.cloud - k.truth * p.cloud).norm(), 2 * k.max_error_mm);
  EXPECT_LT(c.rms_mm, k.max_error_mm);
}

// The test above is sensitive: the same D on the largest or the middle singular value's column
// also gives det R = +1 (so a det check alone passes) but misses the rotation by far more than
// the bound (it turns it ~180 degrees about a singular vector).
TEST(CalibrationKabsch, DOnAnyOtherAxisWouldFailTheCoplanarTest) {
  const CoplanarCase k = coplanar_case(3);
  const Eigen::Matrix3d h = cross_covariance(k.pairs);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  ASSERT_GT(sv(0), sv(1));
  ASSERT_GT(sv(1), 100 * sv(2));  // nearly coplanar: one singular value far below the others
  const double tol_deg = rotation_bound_deg(k.pairs, k.max_error_mm);
  const double det_uv = (svd.matrixU() * svd.matrixV().transpose()).determinant();
  ASSERT_LT(det_uv, 0);
  for (int axis = 0; axis < 3; ++axis) {
    SCOPED_TRACE(axis);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(axis, axis) = det_uv;
    const Eigen::Matrix3d r = svd.matrixU() * d * svd.matrixV().transpose();
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    const double err = angle_deg(r, k.truth.linear());
    if (axis == 2) {
      EXPECT_LT(err, tol_deg);
      EXPECT_LT((r - calibrate(k.pairs).scan_to_robot.linear()).cwiseAbs().maxCoeff(), 1e-12);  // what the library does
    } else {
      EXPECT_GT(err, 90.0) << "the wrong axis must be detectably wrong";
    }
  }
  // nearest_rotation (also used on parsed matrices) takes the same branch.
  EXPECT_LT(angle_deg(nearest_rotation(h), k.truth.linear()), tol_deg);
}

// Many nearly coplanar cases (within 0.025 mm of the plane) with isotropic noise up to 0.3 mm, far
// larger than the offsets: det(H) takes both signs, and every fit is within its bound.
TEST(CalibrationKabsch, NearlyCoplanarWithIsotropicNoiseEitherSignOfDetH) {
  int negative = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    SCOPED_TRACE(seed);
    CoplanarCase k = coplanar_case(seed * 1000, 0.05);
    std::uint64_t st = seed;
    k.max_error_mm = 0;
    for (auto& p : k.pairs) {
      Eigen::Vector3d e;
      for (int d = 0; d < 3; ++d) e[d] = 0.3 / std::sqrt(3.0) * (2 * unit_double(splitmix64(st++)) - 1);
      p.robot = k.truth * p.cloud + e;
      k.max_error_mm = std::max(k.max_error_mm, e.norm());
    }
    if (cross_covariance(k.pairs).determinant() < 0) ++negative;
    const Calibration c = calibrate(k.pairs);
    EXPECT_LT(angle_deg(c.scan_to_robot.linear(), k.truth.linear()), rotation_bound_deg(k.pairs, k.max_error_mm));
  }
  EXPECT_GT(negative, 0) << "no case exercised det(H) < 0";
  EXPECT_LT(negative, 40);
}

// Degenerate input, read from a file: an Error naming the file and the line.
Error error_of(const TempDir& dir, const std::string& csv) {
  const auto path = dir / "pairs.csv";
  write_bytes(path, csv);
  try {
    calibrate(read_point_pairs(path), path.string());
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), path.string());
    return e;
  }
  ADD_FAILURE() << "no error for:\n" << csv;
  return Error("none");
}

TEST(Calibration, DegenerateInputIsAnErrorWithFileAndLine) {
  TempDir dir;
  const Eigen::Isometry3d m = paper_truth();
  auto pairs = make_pairs(m, 0.0);

  // Too few.
  Error e = error_of(dir, csv_of({pairs[0], pairs[1]}));
  EXPECT_NE(e.message().find("at least 3"), std::string::npos) << e.what();

  // A duplicate: row 5 repeats row 2 (lines 3 and 6 of the file, after the header).
  auto dup = std::vector<PointPair>(pairs.begin(), pairs.begin() + 5);
  dup.push_back(pairs[1]);
  e = error_of(dir, csv_of(dup));
  EXPECT_NE(e.message().find("duplicate"), std::string::npos) << e.what();
  EXPECT_NE(e.message().find("line 3"), std::string::npos) << e.what();
  EXPECT_EQ(e.location().kind, Location::Kind::line);
  EXPECT_EQ(e.location().value, 7u);

  // Collinear cloud points (five points along one edge of the part).
  std::vector<PointPair> line;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Vector3d c(100.0 * i, 50.0 * i, -20.0 * i);
    line.push_back({c, m * c, 0});
  }
  e = error_of(dir, csv_of(line));
  EXPECT_NE(e.message().find("one line"), std::string::npos) << e.what();
  EXPECT_EQ(e.location().kind, Location::Kind::line);
  EXPECT_EQ(e.location().value, 6u);
  // Non-collinear cloud, collinear robot points: not a rigid motion either.
  for (int i = 0; i < 5; ++i) line[static_cast<std::size_t>(i)].cloud += Eigen::Vector3d(0, 0, 30.0 * (i % 2));
  e = error_of(dir, csv_of(line));
  EXPECT_NE(e.message().find("robot points"), std::string::npos) << e.what();
}

TEST(Calibration, CsvReaderAcceptsHeaderCommentsAndSeparators) {
  TempDir dir;
  const auto path = dir / "p.csv";
  write_bytes(path, "\xEF\xBB\xBF# picked 2024-05-01\ncloud_x;cloud_y;cloud_z;robot_x;robot_y;robot_z\n\n"
                    "1;2;3;4;5;6\n  7 8 9\t10 11 12\r\n+1e3,-2.5,0,1,1,1\n");
  const auto pairs = read_point_pairs(path);
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0].cloud, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(pairs[0].robot, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(pairs[0].line, 4u);
  EXPECT_EQ(pairs[1].robot, Eigen::Vector3d(10, 11, 12));
  EXPECT_EQ(pairs[2].cloud, Eigen::Vector3d(1000, -2.5, 0));
  EXPECT_EQ(pairs[2].line, 6u);
}

TEST(Calibration, CsvReaderErrorsNameTheLine) {
  TempDir dir;
  const auto path = dir / "bad.csv";
  const auto expect_line = [&](const std::string& text, std::uint64_t line, const std::string& what) {
    write_bytes(path, text);
    try {
      read_point_pairs(path);
      ADD_FAILURE() << "no error for " << text;
    } catch (const Error& e) {
      EXPECT_EQ(e.file(), path.string());
      EXPECT_EQ(e.location().kind, Location::Kind::line) << e.what();
      EXPECT_EQ(e.location().value, line) << e.what();
      EXPECT_NE(e.message().find(what), std::string::npos) << e.what();
    }
  };
  expect_line("1,2,3,4,5,6\n1,2,3,4,5\n", 2, "expected 6 numbers");
  expect_line("a,b,c,d,e,f\n1,2,3,4,5,6\n1,2,x,4,5,6\n", 3, "not a number");
  expect_line("1,2,3,4,5,6\n1,2,nan,4,5,6\n", 2, "not finite");
  expect_line("1,2,3,4,5,6\ncloud_x,cloud_y,cloud_z,robot_x,robot_y,robot_z\n", 2, "not a number");
  EXPECT_THROW(read_point_pairs(dir / "missing.csv"), Error);
}

TEST(Calibration, YamlRoundTrip) {
  TempDir dir;
  const Calibration c = calibrate(make_pairs(paper_truth(), 0.05));
  const std::string yaml = calibration_to_yaml(c);
  write_bytes(dir / "calib.yaml", yaml);
  const Eigen::Isometry3d back = read_calibration(dir / "calib.yaml");
  EXPECT_LT((back.matrix() - c.scan_to_robot.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  const YAML::Node n = YAML::Load(yaml);
  EXPECT_EQ(n["residuals_mm"].size(), 10u);
  EXPECT_DOUBLE_EQ(n["rms_mm"].as<double>(), c.rms_mm);
  EXPECT_EQ(n["flagged_pairs"].size(), 0u);
  // A flat list of 16 is accepted too.
  write_bytes(dir / "flat.yaml", "scan_to_robot: [1, 0, 0, 10, 0, 1, 0, 20, 0, 0, 1, 30, 0, 0, 0, 1]\n");
  EXPECT_EQ(read_calibration(dir / "flat.yaml").translation(), Eigen::Vector3d(10, 20, 30));
  write_bytes(dir / "none.yaml", "rms_mm: 1\n");
  try {
    read_calibration(dir / "none.yaml");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), (dir / "none.yaml").string());
    EXPECT_NE(e.message().find("scan_to_robot"), std::string::npos);
  }
  EXPECT_THROW(read_calibration(dir / "absent.yaml"), Error);
}

TEST(Calibration, ParseMatrix4ValidatesAndOrthonormalises) {
  // The paper's printed matrix is accepted and made an exact rotation (its nearest one).
  const Eigen::Isometry3d m = parse_matrix4(kPaper, "job.yaml");
  EXPECT_LT((m.linear().transpose() * m.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((m.matrix() - paper_truth().matrix()).cwiseAbs().maxCoeff(), 1e-12);

  const auto rejects = [](std::vector<double> v, const std::string& what) {
    try {
      parse_matrix4(v, "job.yaml");
      ADD_FAILURE() << what;
    } catch (const Error& e) {
      EXPECT_EQ(e.file(), "job.yaml");
      EXPECT_NE(e.message().find(what), std::string::npos) << e.what();
    }
  };
  auto scaled = kPaper;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) scaled[static_cast<std::size_t>(4 * i + j)] *= 1.01;
  rejects(scaled, "not orthonormal");
  auto mirrored = kPaper;
  for (int i = 0; i < 3; ++i) mirrored[static_cast<std::size_t>(4 * i)] *= -1;  // flip column 0
  rejects(mirrored, "reflection");
  auto bottom = kPaper;
  bottom[14] = 1;
  rejects(bottom, "bottom row");
  rejects(std::vector<double>(kPaper.begin(), kPaper.begin() + 15), "16 numbers");
  auto nan = kPaper;
  nan[5] = std::nan("");
  rejects(nan, "not finite");
  auto far = kPaper;
  far[7] = 2e6;  // 2 km: no robot cell; an exponent typo away from overflowing the transforms
  rejects(far, "beyond 1 km");
  far[7] = 0.9e6;  // within the bound: accepted
  EXPECT_NO_THROW(parse_matrix4(far, "job.yaml"));
}

// A coordinate beyond 1 km (found by fuzzing: 1.2e170 made the fit's RMS infinite) is refused, in
// the CSV naming its line, and from the library; a cell 100 m from the scan frame still fits.
TEST(Calibration, CoordinatesBeyondAKilometreAreRefused) {
  Eigen::Isometry3d far = paper_truth();
  far.translation() = Eigen::Vector3d(1e5, -2e4, 3e3);
  const Calibration ok = calibrate(make_pairs(far, 0.0));
  EXPECT_LT(ok.rms_mm, 1e-6);
  EXPECT_LT((ok.scan_to_robot.matrix() - far.matrix()).cwiseAbs().maxCoeff(), 1e-6);

  auto pairs = make_pairs(paper_truth(), 0.0);
  pairs[3].robot.y() = 1.2e170;
  try {
    calibrate(pairs, "pairs.csv");
    ADD_FAILURE() << "a 1e170 mm coordinate was fitted";
  } catch (const Error& e) {
    EXPECT_NE(e.message().find("beyond 1 km"), std::string::npos) << e.what();
    EXPECT_EQ(e.location().value, pairs[3].line) << e.what();
  }
  TempDir dir;
  write_bytes(dir / "far.csv", "cloud_x,cloud_y,cloud_z,robot_x,robot_y,robot_z\n1,0,0,1,2e6,1\n");
  try {
    read_point_pairs(dir / "far.csv");
    ADD_FAILURE() << "a 2 km coordinate was read";
  } catch (const Error& e) {
    EXPECT_NE(e.message().find("field 5 is 2e6 mm, beyond 1 km"), std::string::npos) << e.what();
    EXPECT_EQ(e.location().value, 2u) << e.what();
  }
}

// ---- quality: refusing a calibration, with its likely cause ----

// The number after `prefix` in `text` (NaN when absent).
double number_after(const std::string& text, const std::string& prefix) {
  const auto k = text.find(prefix);
  if (k == std::string::npos) return std::nan("");
  return std::strtod(text.c_str() + k + prefix.size(), nullptr);
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(CalibrationCheck, CleanPairsWithTenthMmNoisePass) {
  for (std::uint64_t seed : {7u, 99u, 12345u, 4242u}) {
    SCOPED_TRACE(seed);
    const auto pairs = make_pairs(paper_truth(), 0.1, seed);
    const Calibration c = calibrate(pairs);
    const CalibrationCheck k = check_calibration(pairs, c);
    EXPECT_TRUE(k.ok) << k.problem;
    EXPECT_TRUE(k.problem.empty());
    EXPECT_LT(c.rms_mm, 0.1);
    EXPECT_NEAR(k.similarity_scale, 1.0, 1e-3);   // 0.1 mm over a 600 mm dome
    EXPECT_GT(k.reflection_rms_mm, 100.0);        // a mirror of a dome fits nowhere near
  }
}

// One pair mistyped by 30 mm (the case: RMS ~8 mm, focal points ~8 mm off the part).
TEST(CalibrationCheck, AMistypedPairIsRefusedNamingItsLine) {
  auto pairs = make_pairs(paper_truth(), 0.05);
  pairs[3].robot.x() += 30;  // pair 4, line 5
  const Calibration c = calibrate(pairs);
  EXPECT_GT(c.rms_mm, 5.0);
  const CalibrationCheck k = check_calibration(pairs, c);
  EXPECT_FALSE(k.ok);
  EXPECT_TRUE(has(k.problem, "above the limit 0.5 mm")) << k.problem;
  EXPECT_TRUE(has(k.problem, "mistyped or mis-picked")) << k.problem;
  // Its distance from the fit of the other nine is the typo, within the noise (0.05 mm on each
  // side of the pair, and the other nine's fit error there, also of order 0.05 mm).
  EXPECT_NEAR(number_after(k.problem, "pair 4 (line 5) is "), 30.0, 0.2) << k.problem;
  EXPECT_LT(number_after(k.problem, "fit with RMS "), 0.05) << k.problem;
  EXPECT_EQ(k.problem.find("pair 4 (line 5)"), k.problem.rfind("pair ")) << "only the bad pair is named: " << k.problem;
}

TEST(CalibrationCheck, TwoBadPairsAreBothNamed) {
  auto pairs = make_pairs(paper_truth(), 0.05);
  pairs[1].robot.z() -= 12;
  pairs[7].cloud.y() += 40;
  const CalibrationCheck k = check_calibration(pairs, calibrate(pairs));
  EXPECT_FALSE(k.ok);
  EXPECT_NEAR(number_after(k.problem, "pair 8 (line 9) is "), 40.0, 0.3) << k.problem;
  EXPECT_NEAR(number_after(k.problem, "pair 2 (line 3) is "), 12.0, 0.3) << k.problem;
  EXPECT_TRUE(has(k.problem, "the other 8 pairs")) << k.problem;
}

TEST(CalibrationCheck, UnitMixUpsAreNamed) {
  const auto base = make_pairs(paper_truth(), 0.05);
  struct Mix {
    double robot_factor, cloud_factor, scale;
    const char* says;
  };
  for (const Mix& m : {Mix{0.001, 1, 0.001, "the robot side looks like metres"},
                       Mix{1, 0.001, 1000, "the scan side looks like metres"},
                       Mix{1, 1 / 25.4, 25.4, "the scan side looks like inches"},
                       Mix{1 / 25.4, 1, 1 / 25.4, "the robot side looks like inches"}}) {
    SCOPED_TRACE(m.says);
    auto pairs = base;
    for (auto& p : pairs) {
      p.robot *= m.robot_factor;
      p.cloud *= m.cloud_factor;
    }
    const Calibration c = calibrate(pairs);
    const CalibrationCheck k = check_calibration(pairs, c);
    EXPECT_FALSE(k.ok);
    EXPECT_TRUE(has(k.problem, m.says)) << k.problem;
    // The 0.05 mm noise (in whatever unit the robot side has) changes the scale by ~1e-4.
    EXPECT_NEAR(k.similarity_scale / m.scale, 1.0, 1e-3);
    EXPECT_TRUE(has(k.problem, fmt::format("best-fit scale {:.4g}", k.similarity_scale))) << k.problem;
  }
}

TEST(CalibrationCheck, AMirroredScanFrameIsNamed) {
  auto pairs = make_pairs(paper_truth(), 0.05);
  for (auto& p : pairs) p.cloud.x() = -p.cloud.x();  // a left-handed scanner export
  const Calibration c = calibrate(pairs);
  EXPECT_GT(c.rms_mm, 100.0);
  EXPECT_NEAR(c.scan_to_robot.linear().determinant(), 1.0, 1e-12);
  const CalibrationCheck k = check_calibration(pairs, c);
  EXPECT_FALSE(k.ok);
  EXPECT_TRUE(has(k.problem, "the scan frame looks mirrored")) << k.problem;
  EXPECT_LT(k.reflection_rms_mm, 0.05);  // the mirror explains the pairs to within the noise
  EXPECT_NEAR(number_after(k.problem, "a reflection fits with RMS "), k.reflection_rms_mm, 1e-3 + 1e-2 * k.reflection_rms_mm);
}

// Within the RMS limit, but one pair stands out (3x the median) and is off by more than the limit:
// refused, and that pair is named.
TEST(CalibrationCheck, AFlaggedPairBeyondTheLimitIsRefusedEvenWithinTheRmsLimit) {
  auto pairs = make_pairs(paper_truth(), 0.01);
  pairs[6].robot += Eigen::Vector3d(0.9, -0.6, 0.6);  // 1.24 mm off
  const Calibration c = calibrate(pairs);
  ASSERT_LT(c.rms_mm, 0.5);
  ASSERT_EQ(c.flagged, std::vector<int>{6});
  ASSERT_GT(c.residuals_mm[6], 0.5);
  const CalibrationCheck k = check_calibration(pairs, c);
  EXPECT_FALSE(k.ok);
  EXPECT_TRUE(has(k.problem, "within the limit")) << k.problem;
  EXPECT_NEAR(number_after(k.problem, "pair 7 (line 8) is "), c.residuals_mm[6], 5e-3 * c.residuals_mm[6]) << k.problem;
}

// A pair standing out from very clean pairs but within the limit is noise, not a mis-pick: flagged
// in the table, accepted.
TEST(CalibrationCheck, AFlaggedPairWithinTheLimitIsAccepted) {
  auto pairs = make_pairs(paper_truth(), 0.01);
  pairs[6].robot += Eigen::Vector3d(0.1, -0.1, 0.1);  // 0.17 mm off
  const Calibration c = calibrate(pairs);
  ASSERT_EQ(c.flagged, std::vector<int>{6});
  ASSERT_LT(c.residuals_mm[6], 0.5);
  const CalibrationCheck k = check_calibration(pairs, c);
  EXPECT_TRUE(k.ok) << k.problem;
  // A limit below that pair's residual (and above the RMS) refuses it.
  const double limit = 0.5 * (c.rms_mm + c.residuals_mm[6]);
  EXPECT_FALSE(check_calibration(pairs, c, limit).ok);
}

// Gaussian noise of 0.1 mm RMS (3D) on the robot side, many draws: all pass (a pair past 0.5 mm
// would be a 5-sigma draw).
TEST(CalibrationCheck, GaussianTenthMmNoisePassesEveryTime) {
  const Eigen::Isometry3d truth = paper_truth();
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    SCOPED_TRACE(seed);
    std::vector<PointPair> pairs;
    std::uint64_t st = seed * 7777;
    std::uint64_t line = 2;
    for (const auto& c : cloud_points()) {
      Eigen::Vector3d e;
      for (int d = 0; d < 3; ++d) {  // Box-Muller, sigma 0.1 / sqrt(3) per axis
        const double u1 = std::max(unit_double(splitmix64(st++)), 1e-300), u2 = unit_double(splitmix64(st++));
        e[d] = 0.1 / std::sqrt(3.0) * std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
      }
      pairs.push_back({c, truth * c + e, line++});
    }
    const Calibration c = calibrate(pairs);
    const CalibrationCheck k = check_calibration(pairs, c);
    EXPECT_TRUE(k.ok) << k.problem;
    EXPECT_LT(c.rms_mm, 0.2);
  }
}

// Noise on every pair, no single culprit: the message says so and lists the worst.
TEST(CalibrationCheck, SpreadMisfitIsNotBlamedOnOnePair) {
  const auto pairs = make_pairs(paper_truth(), 3.0, 31);
  const Calibration c = calibrate(pairs);
  ASSERT_GT(c.rms_mm, 0.5);
  const CalibrationCheck k = check_calibration(pairs, c, 0.5);
  EXPECT_FALSE(k.ok);
  EXPECT_TRUE(has(k.problem, "spread over the pairs")) << k.problem;
  EXPECT_FALSE(has(k.problem, "mirrored") || has(k.problem, "metres") || has(k.problem, "inches")) << k.problem;
  // A looser limit accepts the same pairs.
  EXPECT_TRUE(check_calibration(pairs, c, c.rms_mm * 1.01).ok || !c.flagged.empty());
}

TEST(Calibration, YamlRecordsTheQualityAndOldFilesStillLoad) {
  TempDir dir;
  const Calibration c = calibrate(make_pairs(paper_truth(), 0.05));
  write_bytes(dir / "calib.yaml", calibration_to_yaml(c));
  const CalibrationFile f = read_calibration_file(dir / "calib.yaml");
  ASSERT_TRUE(f.rms_mm && f.max_residual_mm && f.pairs);
  EXPECT_EQ(*f.rms_mm, c.rms_mm);  // shortest round-trip numbers
  EXPECT_EQ(*f.max_residual_mm, *std::max_element(c.residuals_mm.begin(), c.residuals_mm.end()));
  EXPECT_EQ(*f.pairs, 10u);
  EXPECT_LT((f.scan_to_robot.matrix() - c.scan_to_robot.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  // A file written before the quality was recorded (or by hand): the matrix only.
  write_bytes(dir / "old.yaml", "scan_to_robot:\n  - [1, 0, 0, 10]\n  - [0, 1, 0, 20]\n  - [0, 0, 1, 30]\n  - [0, 0, 0, 1]\n");
  const CalibrationFile old = read_calibration_file(dir / "old.yaml");
  EXPECT_FALSE(old.rms_mm || old.max_residual_mm || old.pairs);
  EXPECT_EQ(old.scan_to_robot.translation(), Eigen::Vector3d(10, 20, 30));
  // A recorded quality that is not a number >= 0 is an error naming the file, the key and the line.
  const auto rejects = [&](const std::string& extra, const std::string& what, std::uint64_t line) {
    write_bytes(dir / "bad.yaml", "scan_to_robot: [1, 0, 0, 10, 0, 1, 0, 20, 0, 0, 1, 30, 0, 0, 0, 1]\n" + extra);
    try {
      read_calibration_file(dir / "bad.yaml");
      ADD_FAILURE() << extra;
    } catch (const Error& e) {
      EXPECT_EQ(e.file(), (dir / "bad.yaml").string());
      EXPECT_TRUE(has(e.message(), what)) << e.what();
      EXPECT_EQ(e.location().value, line) << e.what();
    }
  };
  rejects("rms_mm: -0.2\n", "rms_mm: must be a finite number >= 0", 2);
  rejects("rms_mm: 0.1\nmax_residual_mm: lots\n", "max_residual_mm: expected a number", 3);
  rejects("rms_mm: [1]\n", "rms_mm: expected a number", 2);
  rejects("rms_mm: .nan\n", "rms_mm: must be a finite number", 2);
  rejects("pairs: 2.5\n", "pairs:", 2);
}

TEST(CalibrateCli, WritesAYamlTheLibraryReads) {
  TempDir dir;
  const auto pairs = make_pairs(paper_truth(), 0.05);
  write_bytes(dir / "pairs.csv", csv_of(pairs));
  const auto r = run_cli({"calibrate", (dir / "pairs.csv").string(), "-o", (dir / "calib.yaml").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("RMS"), std::string::npos) << r.out;
  const Eigen::Isometry3d m = read_calibration(dir / "calib.yaml");
  EXPECT_LT((m.matrix() - calibrate(read_point_pairs(dir / "pairs.csv")).scan_to_robot.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(angle_deg(m.linear(), paper_truth().linear()), 0.01);
}

TEST(CalibrateCli, BadCsvIsOneErrorLineAndExit2) {
  TempDir dir;
  const auto csv = dir / "pairs.csv";
  write_bytes(csv, "cloud_x,cloud_y,cloud_z,robot_x,robot_y,robot_z\n1,2,3,4,5,6\n1,2,3,4,five,6\n");
  const auto r = run_cli({"calibrate", csv.string(), "-o", (dir / "calib.yaml").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(csv.string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("line 3"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "calib.yaml"));
  // Collinear pairs from the command line: exit 2 too.
  write_bytes(csv, "0,0,0,0,0,0\n1,1,1,1,1,1\n2,2,2,2,2,2\n");
  const auto c = run_cli({"calibrate", csv.string()});
  EXPECT_EQ(c.exit_code, 2);
  EXPECT_NE(c.err.find("one line"), std::string::npos) << c.err;
}

// The cases of issue 14 through the command, as a user meets them.
struct CalibrateRun {
  CliResult r;
  bool wrote = false;
  std::string yaml;
};
CalibrateRun calibrate_cli(const TempDir& dir, const std::vector<PointPair>& pairs, std::vector<std::string> extra = {}) {
  write_bytes(dir / "pairs.csv", csv_of(pairs));
  std::filesystem::remove(dir / "calib.yaml");
  std::vector<std::string> args = {"calibrate", (dir / "pairs.csv").string(), "-o", (dir / "calib.yaml").string()};
  args.insert(args.end(), extra.begin(), extra.end());
  CalibrateRun run;
  run.r = run_cli(args);
  run.wrote = std::filesystem::exists(dir / "calib.yaml");
  if (run.wrote) run.yaml = read_bytes(dir / "calib.yaml");
  return run;
}

void expect_refused(const CalibrateRun& run, const TempDir& dir, const std::string& what) {
  EXPECT_EQ(run.r.exit_code, 2) << run.r.err;
  EXPECT_EQ(std::count(run.r.err.begin(), run.r.err.end(), '\n'), 1) << run.r.err;
  EXPECT_EQ(run.r.err.rfind("cleanpath: error: " + (dir / "pairs.csv").string() + ": ", 0), 0u) << run.r.err;
  EXPECT_TRUE(has(run.r.err, what)) << run.r.err;
  EXPECT_TRUE(has(run.r.err, "--accept")) << run.r.err;
  EXPECT_FALSE(run.wrote) << "a refused calibration must not be written";
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"pairs.csv"});  // no temporary left either
}

TEST(CalibrateCli, AMistypedPairIsRefusedNamingItsLineAndNothingIsWritten) {
  TempDir dir;
  auto pairs = make_pairs(paper_truth(), 0.05);
  pairs[3].robot.x() += 30;  // data row 4: line 5 of the CSV (after the header)
  const CalibrateRun run = calibrate_cli(dir, pairs);
  expect_refused(run, dir, "pair 4 (line 5) is ");
  EXPECT_NEAR(number_after(run.r.err, "pair 4 (line 5) is "), 30.0, 0.2) << run.r.err;
  EXPECT_TRUE(has(run.r.out, "FLAGGED")) << run.r.out;  // the table still shows the residuals
}

TEST(CalibrateCli, MetresOnTheRobotSideAreNamed) {
  TempDir dir;
  auto pairs = make_pairs(paper_truth(), 0.05);
  for (auto& p : pairs) p.robot /= 1000;
  expect_refused(calibrate_cli(dir, pairs), dir, "robot side looks like metres (best-fit scale 0.001");
}

TEST(CalibrateCli, AMirroredScanIsNamed) {
  TempDir dir;
  auto pairs = make_pairs(paper_truth(), 0.05);
  for (auto& p : pairs) p.cloud.y() = -p.cloud.y();
  expect_refused(calibrate_cli(dir, pairs), dir, "the scan frame looks mirrored (a reflection fits with RMS 0.0");
}

TEST(CalibrateCli, AcceptWritesARefusedCalibrationWithAWarning) {
  TempDir dir;
  auto pairs = make_pairs(paper_truth(), 0.05);
  pairs[3].robot.x() += 30;
  const CalibrateRun run = calibrate_cli(dir, pairs, {"--accept"});
  EXPECT_EQ(run.r.exit_code, 0) << run.r.err;
  ASSERT_TRUE(run.wrote);
  EXPECT_TRUE(has(run.r.err, "warning")) << run.r.err;
  EXPECT_TRUE(has(run.r.err, "pair 4 (line 5)")) << run.r.err;
  EXPECT_TRUE(has(run.r.err, "written anyway")) << run.r.err;
  const CalibrationFile f = read_calibration_file(dir / "calib.yaml");
  ASSERT_TRUE(f.rms_mm);
  EXPECT_GT(*f.rms_mm, 5.0);  // the bad RMS is on record for `plan` to refuse
}

TEST(CalibrateCli, CleanPairsPassAndAStricterLimitRefusesThem) {
  TempDir dir;
  const auto pairs = make_pairs(paper_truth(), 0.1, 99);
  const CalibrateRun run = calibrate_cli(dir, pairs);
  ASSERT_EQ(run.r.exit_code, 0) << run.r.err;
  EXPECT_TRUE(run.r.err.empty()) << run.r.err;
  ASSERT_TRUE(run.wrote);
  const CalibrationFile f = read_calibration_file(dir / "calib.yaml");
  ASSERT_TRUE(f.rms_mm);
  EXPECT_LT(*f.rms_mm, 0.1);
  EXPECT_LT(angle_deg(f.scan_to_robot.linear(), paper_truth().linear()), 0.02);
  // --max-rms below the pairs' RMS: refused.
  const std::string limit = fmt::format("{}", *f.rms_mm / 2);
  expect_refused(calibrate_cli(dir, pairs, {"--max-rms", limit}), dir, "above the limit");
}

TEST(CalibrateCli, UnitsMetresScalesTheScanSide) {
  TempDir dir;
  auto pairs = make_pairs(paper_truth(), 0.05);
  for (auto& p : pairs) p.cloud /= 1000;  // a scan exported in metres
  // Without --units: the scan side looks like metres.
  expect_refused(calibrate_cli(dir, pairs), dir, "the scan side looks like metres");
  const CalibrateRun run = calibrate_cli(dir, pairs, {"--units", "m"});
  ASSERT_EQ(run.r.exit_code, 0) << run.r.err;
  ASSERT_TRUE(run.wrote);
  EXPECT_TRUE(has(run.yaml, "scan_units: m\n")) << run.yaml;
  // M maps the scan in mm (as `plan --units m` reads it) onto the robot: the paper's M.
  const Eigen::Isometry3d m = read_calibration(dir / "calib.yaml");
  EXPECT_LT(angle_deg(m.linear(), paper_truth().linear()), 0.01);
  EXPECT_LT((m.translation() - paper_truth().translation()).norm(), 0.05);
  // A wrong --units is caught the same way.
  for (auto& p : pairs) p.cloud *= 1000;
  expect_refused(calibrate_cli(dir, pairs, {"--units", "m"}), dir, "scaled from m by --units");
}

}  // namespace
}  // namespace cleanpath::test
