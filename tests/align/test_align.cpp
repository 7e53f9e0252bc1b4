// Alignment (paper 2.1.3) against ground truth: synthetic radomes in random poses (the simulator,
// and independent profile formulas in radome_fixture.hpp), the paper's PCA frame, known axes,
// azimuth zero, degenerate and non-revolved input, real scans, the report and the CLI.
//
// Tolerances (0.3 mm noise along the normal):
//  - axis: 0.2 deg for full scans, 1 deg for one-sided scans (the brief's targets; the fit's
//    statistical error is ~ sigma / (L sqrt(n)), far below, so these bound systematic error).
//  - origin across the axis: 0.1 mm full, 0.5 mm one-sided (a few times the 0.3 mm noise divided
//    by the sqrt of the rim samples; measured ~0.01 mm).
//  - origin along the axis: the base is the median of the lowest point per 5 deg sector, which
//    sits above the true rim by the sampling gap: for lambda fit points per mm of height in a
//    sector the median gap is ln2 / lambda. We allow 3 ln2 / lambda + 3 sigma (see rim_gap_mm).
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <numbers>

#include "align/revolution.hpp"
#include "cleanpath/align/align.hpp"
#include "cleanpath/cloud/io.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/parallel.hpp"
#include "radome_fixture.hpp"
#include "support/test_support.hpp"

namespace cleanpath {
namespace {

using test::angle_deg;

constexpr double kNoise = 0.3;

/// Upper bound of the base-height bias (see the file comment). `fit_points` = min(n, 60000).
double rim_gap_mm(double area_mm2, double radius_mm, std::size_t n) {
  const double fit_points = static_cast<double>(std::min<std::size_t>(n, 60000));
  const double lambda = fit_points * (2 * std::numbers::pi * radius_mm / 72.0) / area_mm2;  // per mm
  return 3 * std::log(2.0) / lambda + 3 * kNoise;
}

std::string expect_error(const PointCloud& c, const AlignParams& p = {}) {
  try {
    align(c, p);
  } catch (const Error& e) {
    return e.message();
  }
  ADD_FAILURE() << "align() did not throw";
  return {};
}

struct Case {
  RadomeShapeKind kind;
  double ld;
  int views;
};

void check_synth(const Case& c, std::uint64_t seed) {
  SynthParams sp;
  sp.shape.kind = c.kind;
  sp.shape.diameter_mm = 900;
  sp.shape.length_mm = c.ld * 900;
  sp.points = 20000;
  sp.views = c.views;
  sp.noise_mm = kNoise;
  sp.pose = "random";
  sp.seed = seed;
  const SynthResult r = synth_radome(sp);
  SCOPED_TRACE(fmt::format("{} L/D {} views {} seed {}", shape_name(c.kind), c.ld, c.views, seed));
  const Frame f = align(r.cloud);
  const Eigen::Vector3d axis = r.truth.pose.linear() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d origin = r.truth.pose.translation();
  EXPECT_LE(angle_deg(f.axis_scan, axis), c.views == 0 ? 0.2 : 1.0);
  const Eigen::Vector3d d = f.origin_scan - origin;
  const double along = d.dot(axis);
  EXPECT_LE((d - along * axis).norm(), c.views == 0 ? 0.1 : 0.5);
  // The simulator samples `points` before occlusion: the fit sees at most that many.
  EXPECT_LE(std::abs(along), rim_gap_mm(r.truth.shape.area_mm2(), 450, r.cloud.size()));
  // The fit leaves the noise; a one-sided scan (a third of the points) adds ~10 % spline error.
  EXPECT_GE(f.fit_rms_mm, 0.9 * kNoise);
  EXPECT_LE(f.fit_rms_mm, (c.views == 0 ? 1.1 : 1.2) * kNoise);
  if (c.views == 0) {
    // The highest sampled point lies below a pointed tip (few points near it): up to 3 % short.
    EXPECT_LE(f.height_mm, 1.01 * sp.shape.length_mm);
    EXPECT_GE(f.height_mm, 0.97 * sp.shape.length_mm);
  }
  EXPECT_NEAR(f.scan_to_part.linear().determinant(), 1.0, 1e-9);
}

const RadomeShapeKind kKinds[] = {RadomeShapeKind::tangent_ogive, RadomeShapeKind::von_karman,
                                  RadomeShapeKind::ellipsoid, RadomeShapeKind::paraboloid,
                                  RadomeShapeKind::blunted_cone};

TEST(AlignSynth, FullScansAllShapesAndAspects) {
  std::uint64_t seed = 11;
  for (RadomeShapeKind k : kKinds)
    for (double ld : {0.5, 1.0, 3.0}) check_synth({k, ld, 0}, seed++);
}

// A single scanner station: half the part is missing, so PCA is biased; the revolution fit is not.
// L/D = 0.5 makes the ellipsoid and the tangent ogive a hemisphere, whose surface fits every axis
// through its centre: there the rim decides (a planar circle through the centre, told from the
// visibility edge, a smaller circle; see align.hpp).
TEST(AlignSynth, OneSidedScans) {
  std::uint64_t seed = 101;
  for (RadomeShapeKind k : kKinds)
    for (double ld : {0.5, 0.6, 1.0, 3.0}) check_synth({k, ld, 1}, seed++);
}

// The hemisphere seen from one side, over several poses (the case the rim alone decides).
TEST(AlignSynth, OneSidedHemispheres) {
  for (std::uint64_t seed = 201; seed < 207; ++seed) check_synth({RadomeShapeKind::ellipsoid, 0.5, 1}, seed);
}

// Independent of the simulator: the profile formulas of the brief (paraboloid R sqrt(1 - z/L),
// ellipsoid R sqrt(1 - (z/L)^2), ...), sampled by the test itself.
TEST(AlignFormula, ProfilesInRandomPoses) {
  using test::Profile;
  std::uint64_t seed = 5;
  for (Profile p : {Profile::paraboloid, Profile::ellipsoid, Profile::ogive, Profile::von_karman, Profile::cone})
    for (double ld : {0.5, 2.0})
      for (bool one_sided : {false, true}) {
        test::TestRadomeParams tp;
        tp.profile = p;
        tp.length = ld * tp.diameter;
        tp.points = 15000;
        tp.one_sided = one_sided;
        tp.seed = seed++;
        const test::TestRadome r = test::make_radome(tp);
        SCOPED_TRACE(test::profile_name(p) + " L/D " + std::to_string(ld) + (one_sided ? " one-sided" : ""));
        const Frame f = align(r.cloud);
        EXPECT_LE(angle_deg(f.axis_scan, r.axis()), one_sided ? 1.0 : 0.2);
        const Eigen::Vector3d d = f.origin_scan - r.origin();
        EXPECT_LE((d - d.dot(r.axis()) * r.axis()).norm(), one_sided ? 0.5 : 0.1);
      }
}

// The rim helpers against ground truth: a hemisphere (sphere radius 450 mm, rim in z = 0).
TEST(AlignRim, BoundaryAndCirclesOfAHemisphere) {
  test::TestRadomeParams tp;
  tp.profile = test::Profile::ellipsoid;
  tp.length = 450;  // L = R: a hemisphere
  tp.points = 15000;
  tp.random_pose = false;
  // Whole surface: the only edge is the rim, one circle of radius 450 mm in z = 0.
  {
    const test::TestRadome r = test::make_radome(tp);
    std::vector<Eigen::Vector3d> pts;
    for (const auto& q : r.cloud.positions) pts.push_back(q.cast<double>());
    const auto bd = align_detail::find_boundary(pts);
    ASSERT_GT(bd.points.size(), 100u);
    // Boundary points lie within a few sampling spacings of the rim. Random sampling leaves the odd
    // interior point with a 150 deg gap among its 20 neighbours: probability ~ 20 (7/12)^19 each
    // (rim.cpp); allow three times the expected count.
    std::size_t near_rim = 0;
    for (std::uint32_t i : bd.points) near_rim += pts[i].z() <= 3 * bd.spacing_mm ? 1 : 0;
    const double false_expected = static_cast<double>(pts.size()) * 20 * std::pow(7.0 / 12.0, 19);
    EXPECT_LE(static_cast<double>(bd.points.size() - near_rim), 3 * false_expected);
    EXPECT_GE(near_rim, 100u);  // the rim is 2 pi 450 mm long; the sampling spacing ~10 mm
    const auto circles = align_detail::find_rim_circles(pts, bd, 0.75 * bd.spacing_mm + 1.0, 200, 4);
    ASSERT_GE(circles.size(), 1u);
    EXPECT_LE(angle_deg(circles[0].normal.cwiseAbs(), Eigen::Vector3d::UnitZ()), 1.0);
    EXPECT_NEAR(circles[0].radius, 450, bd.spacing_mm);
    EXPECT_LE(circles[0].centre.head<2>().norm(), 2.0);
    EXPECT_GE(circles[0].arc_rad, 1.9 * std::numbers::pi);
    const auto sphere = align_detail::fit_sphere(pts);
    EXPECT_LE(sphere.centre.norm(), 0.5);
    EXPECT_NEAR(sphere.radius, 450, 0.5);
    EXPECT_NEAR(sphere.rms_mm, tp.noise, 0.05);
  }
  // One side: two edges, the rim (radius 450 in z = 0) and the visibility edge, whose plane is
  // perpendicular to the view and 450 * 0.05 = 22.5 mm from the centre (culling at n.v = 0.05).
  {
    tp.one_sided = true;
    const test::TestRadome r = test::make_radome(tp);
    std::vector<Eigen::Vector3d> pts;
    for (const auto& q : r.cloud.positions) pts.push_back(q.cast<double>());
    const auto bd = align_detail::find_boundary(pts);
    const auto circles = align_detail::find_rim_circles(pts, bd, 0.75 * bd.spacing_mm + 1.0, 200, 4);
    bool rim = false, edge = false;
    for (const auto& c : circles) {
      if (angle_deg(c.normal.cwiseAbs(), Eigen::Vector3d::UnitZ()) <= 1.0 && std::abs(c.centre.z()) <= 3.0) rim = true;
      const Eigen::Vector3d n = c.normal.dot(tp.view) < 0 ? Eigen::Vector3d(-c.normal) : c.normal;
      if (angle_deg(n, tp.view) <= 2.0 && std::abs(c.centre.dot(tp.view) - 22.5) <= 5.0) edge = true;
    }
    EXPECT_TRUE(rim);
    EXPECT_TRUE(edge);
  }
}

test::TestRadome squat_identity(double tx = 0, double ty = 0, double tz = 0) {
  test::TestRadomeParams tp;
  tp.profile = test::Profile::paraboloid;
  tp.length = 450;
  tp.points = 20000;
  tp.random_pose = false;
  test::TestRadome r = test::make_radome(tp);
  for (auto& q : r.cloud.positions) q += Eigen::Vector3f(static_cast<float>(tx), static_cast<float>(ty), static_cast<float>(tz));
  r.pose.translation() = Eigen::Vector3d(tx, ty, tz);
  return r;
}

TEST(AlignFrame, AzimuthZeroIsScanXProjected) {
  test::TestRadomeParams tp;
  tp.points = 20000;
  tp.seed = 3;
  const test::TestRadome r = test::make_radome(tp);
  const Frame f = align(r.cloud);
  const Eigen::Vector3d a = f.axis_scan;
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - a * a.x();
  x.normalize();
  const Eigen::Matrix3d R = f.scan_to_part.linear();
  EXPECT_LT((R.row(0).transpose() - x).norm(), 1e-12);
  EXPECT_LT((R.row(2).transpose() - a).norm(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  // The origin maps to 0; the apex is at +z.
  EXPECT_LT((f.scan_to_part * f.origin_scan).norm(), 1e-9);
  const Eigen::Vector3d apex = r.pose * Eigen::Vector3d(0, 0, tp.length);
  EXPECT_NEAR((f.scan_to_part * apex).z(), tp.length, 3.0);
  EXPECT_NEAR((f.scan_to_part * apex).head<2>().norm(), 0.0, 1.0);

  // A given reference: part X is that direction projected; the same part gives the same X.
  AlignParams p;
  p.azimuth_ref = Eigen::Vector3d(0.3, -1, 0.2);
  const Frame g = align(r.cloud, p);
  Eigen::Vector3d xr = *p.azimuth_ref - g.axis_scan * g.axis_scan.dot(*p.azimuth_ref);
  xr.normalize();
  EXPECT_LT((g.scan_to_part.linear().row(0).transpose() - xr).norm(), 1e-12);

  // A reference along the axis cannot define azimuth zero.
  p.azimuth_ref = f.axis_scan * 2.0;
  const std::string msg = expect_error(r.cloud, p);
  EXPECT_NE(msg.find("parallel to the axis"), std::string::npos) << msg;
}

TEST(AlignFrame, ScanXAlongAxisFallsBackToScanY) {
  // Axis along scan X: rotate the identity-pose radome +90 deg about Y (shape z -> scan x).
  test::TestRadome r = squat_identity();
  const Eigen::Matrix3f Ry = Eigen::AngleAxisf(static_cast<float>(std::numbers::pi / 2), Eigen::Vector3f::UnitY()).toRotationMatrix();
  for (auto& q : r.cloud.positions) q = Ry * q;
  const Frame f = align(r.cloud);
  EXPECT_LE(angle_deg(f.axis_scan, Eigen::Vector3d::UnitX()), 0.2);
  EXPECT_LE(angle_deg(f.scan_to_part.linear().row(0).transpose(), Eigen::Vector3d::UnitY()), 0.2);
}

TEST(AlignFrame, KnownAxisFitsOnlyThePosition) {
  const test::TestRadome r = squat_identity(120, -80, 40);
  for (const std::string spec : {"z", "0,0,5"}) {
    const Frame f = align(r.cloud, parse_axis_spec(spec));
    EXPECT_EQ(f.axis_scan, Eigen::Vector3d::UnitZ()) << spec;
    EXPECT_LT((f.origin_scan.head<2>() - Eigen::Vector2d(120, -80)).norm(), 0.1) << spec;
    EXPECT_NEAR(f.origin_scan.z(), 40, rim_gap_mm(1.0e6, 450, r.cloud.size())) << spec;
    EXPECT_EQ(f.method, spec == "z" ? "z" : "given");
  }
  // A tilted given axis is taken as given (the fit only moves the line sideways).
  const Frame t = align(r.cloud, parse_axis_spec("0.1,0,1"));
  EXPECT_LT(angle_deg(t.axis_scan, Eigen::Vector3d(0.1, 0, 1)), 1e-9);
}

TEST(AlignPaper, PcaFrameProperRotation) {
  // Squat paraboloid (L/D 0.5): the least-variance direction is the axis, as the paper assumes.
  const test::TestRadome r = squat_identity(10, 20, 30);
  const Frame f = align(r.cloud, parse_axis_spec("paper"));
  EXPECT_EQ(f.method, "paper");
  const Eigen::Matrix3d R = f.scan_to_part.linear();
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);  // eq. 11 would give -1
  EXPECT_LT((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LE(angle_deg(R.row(2).transpose(), Eigen::Vector3d::UnitZ()), 1.0);  // apex up after eq. 10
  EXPECT_GE(f.eigenvalues[0], f.eigenvalues[1]);
  EXPECT_GE(f.eigenvalues[1], f.eigenvalues[2]);
  // Eq. 8: T = -R * centroid.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& q : r.cloud.positions) c += q.cast<double>();
  c /= static_cast<double>(r.cloud.size());
  EXPECT_LT((f.scan_to_part.translation() + R * c).norm(), 1e-6);
  // Eq. 10 after the correction: |z_max| >= |z_min|.
  const PointCloud part = to_part_frame(r.cloud, f);
  const Aabb box = bounding_box(part);
  EXPECT_GE(std::abs(box.max.z()), std::abs(box.min.z()));
}

TEST(AlignPaper, ElongatedRadomeDefeatsThePaperButNotAuto) {
  test::TestRadomeParams tp;
  tp.profile = test::Profile::ogive;
  tp.length = 2 * tp.diameter;  // L/D 2: the axis is the FIRST principal component
  tp.points = 20000;
  tp.seed = 9;
  const test::TestRadome r = test::make_radome(tp);
  const Frame paper = align(r.cloud, parse_axis_spec("paper"));
  EXPECT_GT(angle_deg(paper.axis_scan, r.axis()), 80.0);
  const Frame fit = align(r.cloud);
  EXPECT_LE(angle_deg(fit.axis_scan, r.axis()), 0.2);
}

TEST(AlignInput, DegenerateInputIsAnError) {
  PointCloud c;
  c.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_NE(expect_error(c).find("at least 100"), std::string::npos);
  c.positions.assign(500, Eigen::Vector3f(5, 5, 5));
  EXPECT_NE(expect_error(c).find("coincide"), std::string::npos);
  c.positions.clear();
  for (int i = 0; i < 500; ++i) c.positions.emplace_back(static_cast<float>(i), 2.0f * static_cast<float>(i), 1.0f);
  EXPECT_NE(expect_error(c).find("line"), std::string::npos);
  c.positions.clear();
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) c.positions.emplace_back(static_cast<float>(10 * i), static_cast<float>(10 * j), 7.0f);
  EXPECT_NE(expect_error(c).find("plane"), std::string::npos);
  EXPECT_NE(expect_error(c, parse_axis_spec("z")).find("plane"), std::string::npos);
  c.positions[3].x() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(expect_error(c).find("non-finite"), std::string::npos);
}

TEST(AlignInput, NonRevolvedSurfaceIsRejectedUnlessAxisGiven) {
  // A saddle z = (x^2 - y^2) / 800 over 600 x 600 mm: curved, but no axis makes it revolved.
  PointCloud c;
  for (int i = 0; i < 120; ++i)
    for (int j = 0; j < 120; ++j) {
      const double x = -300 + 5.0 * i, y = -300 + 5.0 * j;
      c.positions.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>((x * x - y * y) / 800));
    }
  const std::string msg = expect_error(c);
  EXPECT_NE(msg.find("not a surface of revolution"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--axis"), std::string::npos) << msg;
  const Frame f = align(c, parse_axis_spec("z"));
  EXPECT_EQ(f.axis_scan, Eigen::Vector3d::UnitZ());
  EXPECT_GT(f.fit_rms_mm, 1.0);  // the report says how poor the revolved model is
}

TEST(AlignInput, ParseAxisSpec) {
  EXPECT_EQ(parse_axis_spec("auto").mode, AxisMode::automatic);
  EXPECT_EQ(parse_axis_spec("paper").mode, AxisMode::paper);
  EXPECT_EQ(parse_axis_spec("x").mode, AxisMode::x);
  EXPECT_EQ(parse_axis_spec("Y").mode, AxisMode::y);
  EXPECT_EQ(parse_axis_spec("z").mode, AxisMode::z);
  const AlignParams g = parse_axis_spec(" 1, 2 ,3");
  EXPECT_EQ(g.mode, AxisMode::given);
  EXPECT_EQ(g.given_axis, Eigen::Vector3d(1, 2, 3));
  AlignParams base;
  base.max_revolution_rms_ratio = 0.05;
  EXPECT_EQ(parse_axis_spec("x", base).max_revolution_rms_ratio, 0.05);
  for (const std::string bad : {"", "w", "1,2", "1,2,3,4", "0,0,0", "1,a,2", "1,,2", "nan,1,1"}) {
    try {
      parse_axis_spec(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("axis"), std::string::npos) << e.what();
    }
  }
}

TEST(AlignOutput, JsonReportRoundTrips) {
  const test::TestRadome r = squat_identity(1, 2, 3);
  const Frame f = align(r.cloud);
  const auto j = nlohmann::json::parse(frame_to_json(f));
  EXPECT_EQ(j["method"], "auto");
  for (int row = 0; row < 4; ++row)
    for (int col = 0; col < 4; ++col)
      EXPECT_DOUBLE_EQ(j["scan_to_part"][row][col].get<double>(), f.scan_to_part.matrix()(row, col));
  EXPECT_DOUBLE_EQ(j["axis_scan"][2].get<double>(), f.axis_scan.z());
  EXPECT_DOUBLE_EQ(j["origin_scan"][0].get<double>(), f.origin_scan.x());
  EXPECT_DOUBLE_EQ(j["eigenvalues_mm2"][0].get<double>(), f.eigenvalues[0]);
  EXPECT_DOUBLE_EQ(j["fit_rms_mm"].get<double>(), f.fit_rms_mm);
}

/// align() with 1 and with 2 threads; expects the same frame (as JSON bytes) and returns it.
Frame align_with_one_and_two_threads(const PointCloud& cloud) {
  set_thread_count(1);
  const Frame a = align(cloud);
  set_thread_count(2);
  const Frame b = align(cloud);
  set_thread_count(0);
  EXPECT_EQ(frame_to_json(a), frame_to_json(b));
  return a;
}

TEST(AlignOutput, SameResultForAnyThreadCount) {
  test::TestRadomeParams tp;
  tp.points = 20000;
  const test::TestRadome r = test::make_radome(tp);
  align_with_one_and_two_threads(r.cloud);
}

// The rim step (boundary neighbours are found in parallel) gives the same bytes too.
TEST(AlignOutput, SameRimResultForAnyThreadCount) {
  test::TestRadomeParams tp;
  tp.profile = test::Profile::ellipsoid;
  tp.length = 450;  // a hemisphere, seen from one side: the rim decides
  tp.points = 15000;
  tp.one_sided = true;
  tp.seed = 77;
  const test::TestRadome r = test::make_radome(tp);
  const Frame a = align_with_one_and_two_threads(r.cloud);
  EXPECT_LE(angle_deg(a.axis_scan, r.axis()), 1.0);
}

TEST(AlignReal, WokDomeAxisIsPlusZ) {
  CLEANPATH_REQUIRE_SHARED(path, "data/snp_wok/part_scan.ply");
  ReadOptions ro;
  ro.units = Units::m;
  const PointCloud c = read_cloud(path, ro);
  const Frame f = align(c);
  // A coarse (1 cm lattice) TSDF reconstruction of a near-spherical cap with a ragged rim: every
  // axis through the sphere's centre fits the surface about as well (1.0-1.3 mm RMS, the mesh
  // lattice error), so only the rim decides (the surface alone lands 9 deg off). The rim, ~230 mm
  // in radius and ragged by +-2.5 mm, fixes its plane's normal to a fraction of a degree; the
  // README only says "axis along +z", so we allow 2 deg for how level the wok stood.
  EXPECT_LE(angle_deg(f.axis_scan, Eigen::Vector3d::UnitZ()), 2.0) << f.axis_scan.transpose();
  EXPECT_GE(f.height_mm, 0.8 * 140);  // README: 0.14 m tall
  EXPECT_LE(f.height_mm, 1.3 * 140);
}

TEST(AlignReal, CurvedPanelIsNotRevolved) {
  CLEANPATH_REQUIRE_SHARED(path, "data/noether/raw_mesh.ply");
  ReadOptions ro;
  ro.units = Units::m;
  const PointCloud c = read_cloud(path, ro);
  const std::string msg = expect_error(c);
  EXPECT_NE(msg.find("not a surface of revolution"), std::string::npos) << msg;
  EXPECT_NO_THROW(align(c, parse_axis_spec("z")));
}

// ---- CLI --------------------------------------------------------------------------------------

TEST(AlignCli, WritesAlignedCloudAndReport) {
  test::TempDir dir;
  const test::TestRadome r = squat_identity(100, 0, 50);
  write_cloud(dir / "scan.ply", r.cloud);
  const auto res = test::run_cli({"align", (dir / "scan.ply").string(), (dir / "part.ply").string(), "--report",
                                  (dir / "align.json").string()});
  ASSERT_EQ(res.exit_code, 0) << res.err;
  EXPECT_NE(res.out.find("axis"), std::string::npos);
  EXPECT_NE(res.out.find("fit RMS"), std::string::npos);
  const PointCloud part = read_cloud(dir / "part.ply");
  ASSERT_EQ(part.size(), r.cloud.size());
  const Aabb box = bounding_box(part);
  EXPECT_NEAR(box.min.z(), 0.0, 2.0);      // base at z = 0
  EXPECT_NEAR(box.max.z(), 450.0, 3.0);    // apex at +z
  EXPECT_NEAR(box.max.x(), 450.0, 3.0);    // centred on the axis
  EXPECT_NEAR(box.min.x(), -450.0, 3.0);
  const auto j = nlohmann::json::parse(test::read_bytes(dir / "align.json"));
  EXPECT_EQ(j["method"], "auto");

  const auto given = test::run_cli({"align", (dir / "scan.ply").string(), (dir / "part2.ply").string(), "--axis",
                                    "0,0,1", "--azimuth-ref", "0,1,0"});
  ASSERT_EQ(given.exit_code, 0) << given.err;
  EXPECT_NE(given.out.find("given"), std::string::npos);
}

TEST(AlignCli, BadInputExitsTwoAndWritesNothing) {
  test::TempDir dir;
  PointCloud plane;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) plane.positions.emplace_back(static_cast<float>(i), static_cast<float>(j), 0.0f);
  write_cloud(dir / "plane.ply", plane);
  const std::string in = (dir / "plane.ply").string();
  const auto bad = [&](std::vector<std::string> args, const std::string& what) {
    const auto res = test::run_cli(args);
    EXPECT_EQ(res.exit_code, 2) << what;
    EXPECT_EQ(res.err.rfind("cleanpath: error: ", 0), 0u) << res.err;
    EXPECT_EQ(std::count(res.err.begin(), res.err.end(), '\n'), 1) << res.err;
    EXPECT_NE(res.err.find(what), std::string::npos) << res.err;
  };
  bad({"align", in, (dir / "out.ply").string(), "--report", (dir / "align.json").string()}, "plane");
  bad({"align", in, (dir / "out.ply").string()}, "plane.ply");  // the message names the file
  bad({"align", in, (dir / "out.ply").string(), "--axis", "sideways"}, "axis");
  bad({"align", in, (dir / "out.ply").string(), "--azimuth-ref", "1,0"}, "--azimuth-ref");
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"plane.ply"});
}

}  // namespace
}  // namespace cleanpath
