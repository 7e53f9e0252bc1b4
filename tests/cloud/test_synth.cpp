// The scanner simulator against closed forms and its own ground truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/parallel.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kD = 900.0;

const RadomeShapeKind kKinds[] = {RadomeShapeKind::tangent_ogive, RadomeShapeKind::von_karman,
                                  RadomeShapeKind::ellipsoid, RadomeShapeKind::paraboloid,
                                  RadomeShapeKind::blunted_cone};

RadomeShape make_shape(RadomeShapeKind kind, double l_over_d) {
  RadomeShape s;
  s.kind = kind;
  s.diameter_mm = kD;
  s.length_mm = l_over_d * kD;
  return s;
}

std::string label(const RadomeShape& s) {
  return shape_name(s.kind) + " L/D " + std::to_string(s.length_mm / s.diameter_mm);
}

// All (shape, L/D) cases of the brief; L/D = 0.5 is valid for every shape (the ogive is then a hemisphere).
std::vector<RadomeShape> all_cases() {
  std::vector<RadomeShape> v;
  for (auto k : kKinds)
    for (double ld : {0.5, 1.0, 3.0}) v.push_back(make_shape(k, ld));
  return v;
}

// Independent of the simulator's parametrisation: the area of the profile r(z) (radius_at only)
// between z0 and z1 as frustums of a fine polyline, graded towards the apex where r' is unbounded.
double polyline_area(const RadomeShape& s, double z0, double z1, int n = 200000) {
  const double L = s.length_mm;
  // z(t) = L (1 - (1 - t)^4) packs nodes near the apex.
  auto z_of = [&](double t) { return L * (1.0 - std::pow(1.0 - t, 4)); };
  auto t_of = [&](double z) { return 1.0 - std::pow(1.0 - z / L, 0.25); };
  const double t0 = t_of(z0), t1 = t_of(z1);
  double a = 0, zp = z_of(t0), rp = s.radius_at(zp);
  for (int i = 1; i <= n; ++i) {
    const double z = z_of(t0 + (t1 - t0) * i / n), r = s.radius_at(z);
    a += kPi * (r + rp) * std::hypot(r - rp, z - zp);
    zp = z;
    rp = r;
  }
  return a;
}

// Closed forms of the lateral area (where they exist).
double closed_form_area(const RadomeShape& s) {
  const double L = s.length_mm, R = 0.5 * s.diameter_mm;
  switch (s.kind) {
    case RadomeShapeKind::paraboloid:
      return kPi * R / (6.0 * L * L) * (std::pow(R * R + 4.0 * L * L, 1.5) - R * R * R);
    case RadomeShapeKind::ellipsoid: {
      if (std::abs(L - R) < 1e-12) return 2.0 * kPi * R * R;
      if (L > R) {  // half prolate spheroid
        const double e = std::sqrt(1.0 - R * R / (L * L));
        return kPi * R * R * (1.0 + L / (R * e) * std::asin(e));
      }
      const double e = std::sqrt(1.0 - L * L / (R * R));  // half oblate spheroid
      return kPi * R * R * (1.0 + (1.0 - e * e) / e * std::atanh(e));
    }
    case RadomeShapeKind::tangent_ogive: {
      const double rho = (R * R + L * L) / (2.0 * R);
      const double a = std::atan2(L, rho - R);
      return 2.0 * kPi * rho * ((R - rho) * a + L);
    }
    case RadomeShapeKind::blunted_cone: {
      // Tangent from the rim P = (R, 0) to the cap circle (centre (0, L - rn), radius rn).
      const double rn = s.nose_radius_mm > 0 ? s.nose_radius_mm : 0.15 * s.diameter_mm;
      const Eigen::Vector2d P(R, 0), C(0, L - rn);
      const double d = (C - P).norm(), t = std::sqrt(d * d - rn * rn), delta = std::asin(rn / d);
      const Eigen::Vector2d dir = (C - P) / d;
      Eigen::Vector2d best(0, 0);
      for (double sgn : {-1.0, 1.0}) {
        const Eigen::Vector2d rd = Eigen::Rotation2Dd(sgn * delta) * dir;
        const Eigen::Vector2d T = P + t * rd;
        if (T.x() > best.x()) best = T;
      }
      return kPi * (R + best.x()) * t + 2.0 * kPi * rn * (L - best.y());
    }
    case RadomeShapeKind::von_karman: break;
  }
  return std::nan("");
}

SynthParams params_for(const RadomeShape& s, std::size_t points, const std::string& pose = "identity") {
  SynthParams p;
  p.shape = s;
  p.points = points;
  p.pose = pose;
  return p;
}

Eigen::Vector3d to_shape(const SynthTruth& t, const Eigen::Vector3f& p) {
  return t.pose.inverse() * p.cast<double>();
}

double angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

// ---- Shapes -----------------------------------------------------------------------------------

TEST(SynthShape, ParseAndNames) {
  for (auto k : kKinds) EXPECT_EQ(parse_shape(shape_name(k)), k);
  EXPECT_EQ(parse_shape("tangent-ogive"), RadomeShapeKind::tangent_ogive);
  EXPECT_EQ(parse_shape("haack"), RadomeShapeKind::von_karman);
  EXPECT_TRUE(contains(error_of([] { parse_shape("cone"); }), "unknown radome shape 'cone'"));
}

TEST(SynthShape, RadiusIsRAtBaseAndZeroAtApex) {
  for (const auto& s : all_cases()) {
    SCOPED_TRACE(label(s));
    EXPECT_NO_THROW(s.validate());
    EXPECT_NEAR(s.radius_at(0.0), 0.5 * s.diameter_mm, 1e-9);
    EXPECT_EQ(s.radius_at(s.length_mm), 0.0);
    EXPECT_NEAR(s.radius_at(s.length_mm * (1 - 1e-12)), 0.0, 1e-3);
    // Monotone decreasing profile.
    double prev = s.radius_at(0.0);
    for (int i = 1; i <= 1000; ++i) {
      const double r = s.radius_at(s.length_mm * i / 1000.0);
      EXPECT_LE(r, prev + 1e-9);
      prev = r;
    }
  }
}

TEST(SynthShape, ProfilesMatchTheirFormulas) {
  const double R = 450, L = 1350;
  const double z = 700;
  auto shape = [&](RadomeShapeKind k) { RadomeShape s; s.kind = k; s.length_mm = L; s.diameter_mm = 2 * R; return s; };
  const double rho = (R * R + L * L) / (2 * R);
  EXPECT_NEAR(shape(RadomeShapeKind::tangent_ogive).radius_at(z), std::sqrt(rho * rho - z * z) + R - rho, 1e-9);
  const double th = std::acos(1 - 2 * (L - z) / L);
  EXPECT_NEAR(shape(RadomeShapeKind::von_karman).radius_at(z), R / std::sqrt(kPi) * std::sqrt(th - std::sin(2 * th) / 2), 1e-9);
  EXPECT_NEAR(shape(RadomeShapeKind::ellipsoid).radius_at(z), R * std::sqrt(1 - (z / L) * (z / L)), 1e-9);
  EXPECT_NEAR(shape(RadomeShapeKind::paraboloid).radius_at(z), R * std::sqrt(1 - z / L), 1e-9);
  // Blunted cone: the cap is a sphere of radius rn centred at L - rn.
  const RadomeShape bc = shape(RadomeShapeKind::blunted_cone);
  const double rn = 0.15 * 2 * R;
  EXPECT_NEAR(bc.radius_at(L - rn / 2), std::sqrt(rn * rn - rn * rn / 4), 1e-9);
  // Near the base it is a straight cone: r linear in z.
  EXPECT_NEAR(bc.radius_at(100) - bc.radius_at(0), bc.radius_at(200) - bc.radius_at(100), 1e-9);
}

TEST(SynthShape, InvalidShapesAreClearErrors) {
  RadomeShape s = make_shape(RadomeShapeKind::tangent_ogive, 0.4);
  EXPECT_TRUE(contains(error_of([&] { s.validate(); }), "tangent ogive needs length >= diameter/2"));
  s = make_shape(RadomeShapeKind::ellipsoid, 1);
  s.length_mm = 0;
  EXPECT_TRUE(contains(error_of([&] { s.validate(); }), "length must be > 0"));
  s = make_shape(RadomeShapeKind::ellipsoid, 1);
  s.diameter_mm = -3;
  EXPECT_TRUE(contains(error_of([&] { s.validate(); }), "diameter must be > 0"));
  s = make_shape(RadomeShapeKind::blunted_cone, 1);
  s.nose_radius_mm = 500;
  EXPECT_TRUE(contains(error_of([&] { s.validate(); }), "nose radius"));
  s.nose_radius_mm = std::nan("");
  EXPECT_TRUE(contains(error_of([&] { s.validate(); }), "nose radius"));
}

TEST(SynthShape, AreaMatchesClosedForms) {
  for (const auto& s : all_cases()) {
    SCOPED_TRACE(label(s));
    const double a = s.area_mm2();
    const double exact = closed_form_area(s);
    if (!std::isnan(exact)) {
      EXPECT_NEAR(a / exact, 1.0, 1e-6);
    }
    // Every shape (von Karman has no closed form) against an independent polyline quadrature.
    EXPECT_NEAR(a / polyline_area(s, 0, s.length_mm), 1.0, 2e-5);
  }
}

TEST(SynthShape, DistanceOfPointsOffsetAlongTheNormal) {
  for (const auto& s : all_cases()) {
    SCOPED_TRACE(label(s));
    const double L = s.length_mm;
    for (int i = 0; i < 40; ++i) {
      const double z = L * (0.001 + 0.849 * i / 39.0), phi = 0.7 + 0.37 * i;  // from 1e-3 L above the rim
      const double r = s.radius_at(z);
      const Eigen::Vector3d p(r * std::cos(phi), r * std::sin(phi), z);
      // Analytic normal of rho - r(z) = 0 (central difference of the profile, away from the apex).
      const double h = 1e-4, drdz = (s.radius_at(z + h) - s.radius_at(z - h)) / (2 * h);
      const Eigen::Vector3d n = Eigen::Vector3d(std::cos(phi), std::sin(phi), -drdz).normalized();
      EXPECT_LT(angle(s.normal_at(p), n), 1e-6);
      EXPECT_LT(s.distance_to_surface(p), 1e-6);
      for (double d : {0.5, 5.0, 40.0, -1.0, -5.0}) {
        const Eigen::Vector3d q = p + d * n;
        EXPECT_NEAR(s.distance_to_surface(q), std::abs(d), 1e-6) << "z " << z << " d " << d;
        EXPECT_LT((s.closest_point(q) - p).norm(), 1e-5) << "z " << z << " d " << d;
      }
    }
    // Above the apex on the axis, and beyond the base rim (the rim is the closest point).
    EXPECT_NEAR(s.distance_to_surface({0, 0, L + 50}), 50.0, 1e-6);
    const double R = 0.5 * s.diameter_mm;
    EXPECT_NEAR(s.distance_to_surface({R + 10, 0, -10}), 10 * std::sqrt(2.0), 1e-6);
    EXPECT_LT((s.closest_point({0, R + 10, -10}) - Eigen::Vector3d(0, R, 0)).norm(), 1e-6);
    // Inside near the apex: 2 mm below a smooth apex whose curvature radius exceeds 2 mm (ellipsoid
    // R^2/L, paraboloid R^2/(2L), blunted cone rn) the apex is the closest point; the pointed ogive
    // (L > R; at L = R it is a hemisphere) and the von Karman tip (infinite curvature) have their
    // sides closer.
    const double d_apex = s.distance_to_surface({0, 0, L - 2.0});
    if ((s.kind == RadomeShapeKind::tangent_ogive && L > 0.5 * s.diameter_mm) || s.kind == RadomeShapeKind::von_karman) {
      EXPECT_LT(d_apex, 2.0);
    } else {
      EXPECT_NEAR(d_apex, 2.0, 1e-6);
    }
  }
}

TEST(SynthShape, DistanceInsideAHemisphereCentreIsItsRadius) {
  // Every point of the surface is equidistant from the centre: a degenerate case for the minimiser.
  const RadomeShape s = make_shape(RadomeShapeKind::ellipsoid, 0.5);
  EXPECT_NEAR(s.distance_to_surface({0, 0, 0}), 450.0, 1e-6);
  EXPECT_NEAR(s.distance_to_surface({0, 0, 100}), 350.0, 1e-6);
}

// ---- Sampling ---------------------------------------------------------------------------------

TEST(Synth, NoiseFreePointsLieOnTheSurfaceWithTrueNormals) {
  for (const auto& s : all_cases()) {
    SCOPED_TRACE(label(s));
    const SynthResult r = synth_radome(params_for(s, 3000, "random"));
    ASSERT_EQ(r.cloud.size(), 3000u);
    ASSERT_EQ(r.cloud.normals.size(), 3000u);
    double worst_d = 0, worst_a = 0;
    for (std::size_t i = 0; i < r.cloud.size(); ++i) {
      const Eigen::Vector3d p = to_shape(r.truth, r.cloud.positions[i]);
      const Eigen::Vector3d n = r.truth.pose.linear().transpose() * r.cloud.normals[i].cast<double>();
      worst_d = std::max(worst_d, s.distance_to_surface(p));
      worst_a = std::max(worst_a, angle(n, s.normal_at(p)));
      EXPECT_NEAR(n.norm(), 1.0, 1e-6);
    }
    EXPECT_LE(worst_d, 1e-3);
    EXPECT_LE(worst_a, 1e-4);
  }
}

TEST(Synth, AreaUniformInEqualAreaBandsAndAzimuth) {
  constexpr std::size_t n = 200000;
  constexpr int kBands = 10, kSectors = 8;
  for (auto kind : kKinds)
    for (double ld : {0.5, 3.0}) {
      const RadomeShape s = make_shape(kind, ld);
      SCOPED_TRACE(label(s));
      // Band edges from the independent cumulative area (polyline, from the base), interpolated.
      constexpr int kSteps = 20000;
      std::vector<double> zs{0.0}, cum{0.0};
      for (int i = 1; i <= kSteps; ++i) {
        zs.push_back(s.length_mm * (1.0 - std::pow(1.0 - double(i) / kSteps, 4)));
        cum.push_back(cum.back() + polyline_area(s, zs[zs.size() - 2], zs.back(), 4));
      }
      std::vector<double> edges{0.0};
      for (int b = 1; b < kBands; ++b) {
        const double target = cum.back() * b / kBands;
        const auto k = static_cast<std::size_t>(std::upper_bound(cum.begin(), cum.end(), target) - cum.begin());
        edges.push_back(zs[k - 1] + (zs[k] - zs[k - 1]) * (target - cum[k - 1]) / (cum[k] - cum[k - 1]));
      }
      const SynthResult r = synth_radome(params_for(s, n));
      std::vector<int> band(kBands, 0), sector(kSectors, 0);
      for (const auto& p : r.cloud.positions) {
        band[static_cast<std::size_t>(std::upper_bound(edges.begin(), edges.end(), double(p.z())) - edges.begin() - 1)]++;
        const double phi = std::atan2(double(p.y()), double(p.x())) + kPi;
        sector[std::min(kSectors - 1, static_cast<int>(phi / (2 * kPi) * kSectors))]++;
      }
      const double pb = 1.0 / kBands, ps = 1.0 / kSectors;
      for (int b = 0; b < kBands; ++b)
        EXPECT_NEAR(band[b], n * pb, 5 * std::sqrt(n * pb * (1 - pb))) << "band " << b;
      for (int k = 0; k < kSectors; ++k)
        EXPECT_NEAR(sector[k], n * ps, 5 * std::sqrt(n * ps * (1 - ps))) << "sector " << k;
    }
}

TEST(Synth, NoiseIsGaussianAlongTheNormalWithTheGivenSigma) {
  SynthParams p = params_for(make_shape(RadomeShapeKind::tangent_ogive, 1.333), 20000, "random");
  p.noise_mm = 0.5;
  const SynthResult r = synth_radome(p);
  double sum2 = 0, within1 = 0;
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    const Eigen::Vector3d q = to_shape(r.truth, r.cloud.positions[i]);
    const double d = p.shape.distance_to_surface(q);
    sum2 += d * d;
    within1 += d <= 0.5;
  }
  const double n = static_cast<double>(r.cloud.size());
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.5, 0.5 * 0.03);  // sigma within 3 % (n = 20000: 0.5 % std error)
  EXPECT_NEAR(within1 / n, 0.6827, 0.02);            // Gaussian: 68 % within one sigma
}

TEST(Synth, OneViewSeesOnlyTheFacingSide) {
  SynthParams p = params_for(make_shape(RadomeShapeKind::tangent_ogive, 1.333), 50000, "20,-30,45,100,200,-300");
  p.views = 1;
  const SynthResult r = synth_radome(p);
  ASSERT_EQ(r.truth.stations.size(), 1u);
  const Eigen::Vector3d st = r.truth.stations[0];
  EXPECT_NEAR(std::hypot(st.x(), st.y()), 1.5 * p.shape.length_mm, 1e-9);  // 1.5 max(L, D)
  EXPECT_GT(r.truth.occluded_removed, 20000u);
  EXPECT_EQ(r.truth.surface_points + r.truth.occluded_removed, p.points);
  EXPECT_EQ(r.cloud.size(), r.truth.surface_points);
  const double st_phi = std::atan2(st.y(), st.x());
  int far_side = 0;
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    const Eigen::Vector3d q = to_shape(r.truth, r.cloud.positions[i]);
    const Eigen::Vector3d n = r.truth.pose.linear().transpose() * r.cloud.normals[i].cast<double>();
    const Eigen::Vector3d v = st - q;
    ASSERT_GT(n.dot(v), 0.0);
    ASSERT_LE(angle(n, v), 80.0 * kPi / 180.0 + 1e-6);
    double dphi = std::remainder(std::atan2(q.y(), q.x()) - st_phi, 2 * kPi);
    if (std::abs(dphi) > kPi / 2) ++far_side;
    EXPECT_LT(std::abs(dphi), 2 * kPi / 3);  // nothing behind the part
  }
  EXPECT_LT(far_side, static_cast<int>(r.cloud.size() / 50));
  // More stations see more of the part.
  p.views = 4;
  EXPECT_LT(synth_radome(p).truth.occluded_removed, r.truth.occluded_removed);
}

TEST(Synth, HolesLeaveNoPointsWithinTheirRadius) {
  SynthParams p = params_for(make_shape(RadomeShapeKind::von_karman, 1.0), 50000, "random");
  p.holes = 6;
  p.hole_radius_mm = 60;
  const SynthResult r = synth_radome(p);
  ASSERT_EQ(r.truth.hole_centres.size(), 6u);
  EXPECT_GT(r.truth.hole_removed, 0u);
  EXPECT_EQ(r.truth.surface_points + r.truth.hole_removed, p.points);
  for (const auto& c : r.truth.hole_centres) EXPECT_LT(p.shape.distance_to_surface(c), 1e-6);
  // Expected removed count: each disc holds about pi r^2 / area of the points (discs may overlap).
  const double expected = 6 * kPi * 60 * 60 / p.shape.area_mm2() * p.points;
  EXPECT_LT(static_cast<double>(r.truth.hole_removed), expected * 1.1 + 50);
  EXPECT_GT(static_cast<double>(r.truth.hole_removed), expected * 0.3);
  for (const auto& pf : r.cloud.positions) {
    const Eigen::Vector3d q = to_shape(r.truth, pf);
    for (const auto& c : r.truth.hole_centres) ASSERT_GT((q - c).norm(), 60.0 - 1e-3);
  }
}

TEST(Synth, OutlierAndStandCountsMatchTheTruth) {
  SynthParams p = params_for(make_shape(RadomeShapeKind::paraboloid, 1.0), 30000, "random");
  p.outliers = 0.02;
  p.stand = true;
  p.views = 3;
  const SynthResult r = synth_radome(p);
  const auto count = [&](std::uint8_t l) { return static_cast<std::size_t>(std::count(r.label.begin(), r.label.end(), l)); };
  EXPECT_EQ(r.label.size(), r.cloud.size());
  EXPECT_EQ(count(0), r.truth.surface_points);
  EXPECT_EQ(count(1), r.truth.outlier_points);
  EXPECT_EQ(count(2), r.truth.stand_points);
  EXPECT_EQ(r.truth.outlier_points, 600u);
  EXPECT_GT(r.truth.stand_points, 0u);
  const double R = 450, L = 900;
  int off_surface = 0;
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    const Eigen::Vector3d q = to_shape(r.truth, r.cloud.positions[i]);
    if (r.label[i] == 2) {
      EXPECT_LT(q.z(), -5.0);  // the stand is under the rim
    }
    if (r.label[i] == 1) {
      // Inside the bounding box enlarged by 20 % (flying pixels may stray up to 150 mm along a ray).
      EXPECT_LE(std::hypot(q.x(), q.y()), std::sqrt(2.0) * 1.2 * R + 160);
      EXPECT_GE(q.z(), -0.1 * L - 160);
      EXPECT_LE(q.z(), 1.1 * L + 160);
      off_surface += p.shape.distance_to_surface(q) > 1.0;
    }
  }
  EXPECT_GT(off_surface, 500);  // outliers are off the surface
}

TEST(Synth, SameSeedSameBytesDifferentSeedDifferent) {
  SynthParams p = params_for(make_shape(RadomeShapeKind::blunted_cone, 1.0), 30000, "random");
  p.noise_mm = 0.2;
  p.outliers = 0.01;
  p.holes = 3;
  p.views = 2;
  p.stand = true;
  const SynthResult a = synth_radome(p);
  const SynthResult b = synth_radome(p);
  EXPECT_EQ(a.cloud.positions, b.cloud.positions);
  EXPECT_EQ(a.cloud.normals, b.cloud.normals);
  EXPECT_EQ(a.label, b.label);
  EXPECT_EQ(truth_to_json(a.truth, p), truth_to_json(b.truth, p));
  set_thread_count(1);
  const SynthResult one = synth_radome(p);
  set_thread_count(2);
  const SynthResult two = synth_radome(p);
  set_thread_count(0);
  EXPECT_EQ(one.cloud.positions, a.cloud.positions);
  EXPECT_EQ(two.cloud.positions, a.cloud.positions);
  EXPECT_EQ(two.cloud.normals, a.cloud.normals);
  p.seed = 2;
  const SynthResult c = synth_radome(p);
  EXPECT_NE(c.cloud.positions, a.cloud.positions);
  EXPECT_FALSE(c.truth.pose.matrix().isApprox(a.truth.pose.matrix()));
}

TEST(Synth, PoseStrings) {
  const Eigen::Isometry3d T = synth_pose("10, 20, 30, 1, 2, 3", 1);
  const double d = kPi / 180;
  const Eigen::Matrix3d Rx = Eigen::AngleAxisd(10 * d, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d Ry = Eigen::AngleAxisd(20 * d, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(30 * d, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_TRUE(T.linear().isApprox(Rz * Ry * Rx, 1e-14));
  EXPECT_EQ(T.translation(), Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(synth_pose("identity", 5).matrix().isIdentity());
  // Random: a rotation, translation within +-2000, seed dependent; the rotation axis z' spreads
  // over the sphere (mean of z' over many seeds near 0).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::uint64_t s = 1; s <= 2000; ++s) {
    const Eigen::Isometry3d P = synth_pose("random", s);
    ASSERT_LT((P.linear().transpose() * P.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    ASSERT_GT(P.linear().determinant(), 0);
    ASSERT_LE(P.translation().cwiseAbs().maxCoeff(), 2000.0);
    mean += P.linear().col(2);
  }
  EXPECT_LT((mean / 2000).norm(), 0.1);  // uniform: |mean| ~ 1/sqrt(3 n) = 0.013
  EXPECT_FALSE(synth_pose("random", 1).isApprox(synth_pose("random", 2)));
  for (const char* bad : {"1,2,3", "a,b,c,d,e,f", "1,2,3,4,5,6,7", "sideways", "1,2,3,4,5,inf"})
    EXPECT_TRUE(contains(error_of([&] { synth_pose(bad, 1); }), "--pose")) << bad;
}

TEST(Synth, BadParamsAreClearErrors) {
  const SynthParams good = params_for(make_shape(RadomeShapeKind::ellipsoid, 1.0), 100);
  auto err = [&](auto mutate) {
    SynthParams p = good;
    mutate(p);
    return error_of([&] { synth_radome(p); });
  };
  EXPECT_TRUE(contains(err([](SynthParams& p) { p.points = 0; }), "--points must be > 0"));
  EXPECT_TRUE(contains(err([](SynthParams& p) { p.points = 1'000'000'000; }), "above the limit"));
  EXPECT_TRUE(contains(err([](SynthParams& p) { p.views = -1; }), "--views must be >= 0"));
  EXPECT_TRUE(contains(err([](SynthParams& p) { p.noise_mm = -0.1; }), "--noise"));
  EXPECT_TRUE(contains(err([](SynthParams& p) { p.outliers = 1.0; }), "--outliers"));
  EXPECT_TRUE(contains(err([](SynthParams& p) { p.outliers = -0.01; }), "--outliers"));
  EXPECT_TRUE(contains(err([](SynthParams& p) { p.holes = -2; }), "--holes"));
  EXPECT_TRUE(contains(err([](SynthParams& p) { p.hole_radius_mm = 0; }), "--hole-radius"));
  EXPECT_TRUE(contains(err([](SynthParams& p) { p.shape.length_mm = -5; }), "length must be > 0"));
  EXPECT_TRUE(contains(err([](SynthParams& p) { p.pose = "1,2"; }), "--pose"));
}

// ---- Truth file -------------------------------------------------------------------------------

TEST(SynthTruth, RoundTripsExactly) {
  SynthParams p = params_for(make_shape(RadomeShapeKind::blunted_cone, 1.2), 5000, "random");
  p.holes = 2;
  p.views = 3;
  p.seed = 0xfedcba9876543210ULL;
  const SynthResult r = synth_radome(p);
  test::TempDir dir;
  write_file_atomic(dir / "t.truth.json", truth_to_json(r.truth, p));
  const SynthTruth t = read_truth(dir / "t.truth.json");
  EXPECT_EQ(t.shape.kind, r.truth.shape.kind);
  EXPECT_EQ(t.shape.length_mm, r.truth.shape.length_mm);
  EXPECT_EQ(t.shape.nose_radius_mm, 0.15 * 900);  // the effective nose radius is written
  EXPECT_EQ(t.pose.matrix(), r.truth.pose.matrix());  // bit exact
  EXPECT_EQ(t.surface_points, r.truth.surface_points);
  EXPECT_EQ(t.occluded_removed, r.truth.occluded_removed);
  EXPECT_EQ(t.hole_removed, r.truth.hole_removed);
  EXPECT_EQ(t.seed, p.seed);
  EXPECT_EQ(t.hole_centres, r.truth.hole_centres);
  EXPECT_EQ(t.stations, r.truth.stations);
  // Stable key order.
  const std::string js = truth_to_json(r.truth, p);
  EXPECT_LT(js.find("\"shape\""), js.find("\"pose_shape_to_file\""));
  EXPECT_LT(js.find("\"pose_shape_to_file\""), js.find("\"counts\""));
}

TEST(SynthTruth, MalformedFilesAreErrorsNamingTheFile) {
  const SynthParams p = params_for(make_shape(RadomeShapeKind::ellipsoid, 1.0), 100);
  const std::string good = truth_to_json(synth_radome(p).truth, p);
  test::TempDir dir;
  const auto path = dir / "bad.truth.json";
  auto err = [&](const std::string& bytes) {
    test::write_bytes(path, bytes);
    return error_of([&] { read_truth(path); });
  };
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };
  std::string e = err("{ \"shape\": ");
  EXPECT_TRUE(contains(e, "bad.truth.json") && contains(e, "not valid JSON")) << e;
  e = err("");
  EXPECT_TRUE(contains(e, "bad.truth.json") && contains(e, "not valid JSON")) << e;
  e = err("[1, 2]");
  EXPECT_TRUE(contains(e, "bad.truth.json") && contains(e, "JSON object")) << e;
  e = err(replaced("\"kind\": \"ellipsoid\"", "\"kind\": \"blob\""));
  EXPECT_TRUE(contains(e, "bad.truth.json") && contains(e, "unknown radome shape")) << e;
  e = err(replaced("\"length_mm\"", "\"len\""));
  EXPECT_TRUE(contains(e, "bad.truth.json") && contains(e, "missing 'shape.length_mm'")) << e;
  e = err(replaced("\"diameter_mm\": 900.0", "\"diameter_mm\": \"wide\""));
  EXPECT_TRUE(contains(e, "shape.diameter_mm") && contains(e, "finite number")) << e;
  e = err(replaced("\"diameter_mm\": 900.0", "\"diameter_mm\": -900.0"));
  EXPECT_TRUE(contains(e, "diameter must be > 0")) << e;
  e = err(replaced("\"pose_shape_to_file\": [\n    1.0,", "\"pose_shape_to_file\": [\n    2.0,"));
  EXPECT_TRUE(contains(e, "bad.truth.json") && contains(e, "not a rigid transform")) << e;
  e = err(replaced("\"surface_points\": 100", "\"surface_points\": -1"));
  EXPECT_TRUE(contains(e, "counts.surface_points")) << e;
  e = err(replaced("\"seed\": 1", "\"seed\": 1.5"));
  EXPECT_TRUE(contains(e, "'seed'")) << e;
  e = error_of([&] { read_truth(dir / "absent.truth.json"); });
  EXPECT_TRUE(contains(e, "absent.truth.json")) << e;
}

// ---- CLI --------------------------------------------------------------------------------------

TEST(SynthCli, WritesScanAndTruthIdenticallyForAnyThreadCount) {
  test::TempDir dir;
  const std::vector<std::string> args{"synth", "radome", "-o", (dir / "a.ply").string(), "--shape", "von-karman",
                                      "--points", "20000", "--views", "2", "--noise", "0.1", "--outliers", "0.01",
                                      "--holes", "2", "--stand", "--pose", "random", "--seed", "7"};
  std::vector<std::string> one{"--threads", "1"}, two{"--threads", "2"};
  one.insert(one.end(), args.begin(), args.end());
  two.insert(two.end(), args.begin(), args.end());
  two[5] = (dir / "b.ply").string();
  const auto r1 = test::run_cli(one);
  ASSERT_EQ(r1.exit_code, 0) << r1.err;
  const auto r2 = test::run_cli(two);
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_TRUE(contains(r1.out, "a.ply")) << r1.out;
  EXPECT_EQ(std::count(r1.out.begin(), r1.out.end(), '\n'), 1);
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"a.ply", "a.truth.json", "b.ply", "b.truth.json"}));
  EXPECT_EQ(test::read_bytes(dir / "a.ply"), test::read_bytes(dir / "b.ply"));
  EXPECT_EQ(test::read_bytes(dir / "a.truth.json"), test::read_bytes(dir / "b.truth.json"));
  const SynthTruth t = read_truth(dir / "a.truth.json");
  EXPECT_EQ(t.shape.kind, RadomeShapeKind::von_karman);
  EXPECT_EQ(t.seed, 7u);
  const PointCloud c = read_cloud(dir / "a.ply");
  EXPECT_EQ(c.size(), t.surface_points + t.outlier_points + t.stand_points);
}

TEST(SynthCli, BadParamsExit2WithOneLineAndNoOutput) {
  test::TempDir dir;
  const std::string out = (dir / "s.ply").string();
  const std::vector<std::vector<std::string>> cases{
      {"synth", "radom", "-o", out},
      {"synth", "radome", "-o", out, "--length", "0"},
      {"synth", "radome", "-o", out, "--diameter", "-900"},
      {"synth", "radome", "-o", out, "--length", "300"},  // ogive shorter than its radius
      {"synth", "radome", "-o", out, "--outliers", "1"},
      {"synth", "radome", "-o", out, "--outliers", "-0.5"},
      {"synth", "radome", "-o", out, "--views", "-1"},
      {"synth", "radome", "-o", out, "--points", "0"},
      {"synth", "radome", "-o", out, "--hole-radius", "0"},
      {"synth", "radome", "-o", out, "--shape", "cone"},
      {"synth", "radome", "-o", out, "--pose", "1,2,3"},
      {"synth", "radome", "-o", out, "--encoding", "zip"},
      {"synth", "radome", "-o", (dir / "s.weird").string()},
      {"synth", "radome"},
  };
  for (const auto& args : cases) {
    const auto r = test::run_cli(args);
    std::string joined;
    for (const auto& a : args) joined += a + " ";
    EXPECT_EQ(r.exit_code, 2) << joined;
    EXPECT_EQ(r.err.rfind("cleanpath: error: ", 0), 0u) << joined << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << joined << ": " << r.err;
    EXPECT_TRUE(dir.entries().empty()) << joined;
  }
  const auto r = test::run_cli({"synth", "radom", "-o", out});
  EXPECT_TRUE(contains(r.err, "unknown target 'radom'") && contains(r.err, "available: radome")) << r.err;
}

// ---- Hollow shells (issue 17): inner skin, rim face, apex down ----------------------------------

TEST(SynthHollow, OuterSkinUnchangedInnerAtTheWallRimAtTheBase) {
  constexpr double kWall = 12.0;
  for (const RadomeShapeKind kind : kKinds) {
    const RadomeShape s = make_shape(kind, kind == RadomeShapeKind::ellipsoid ? 0.6 : 1.3);
    SCOPED_TRACE(label(s));
    SynthParams p = params_for(s, 20000, "random");
    const SynthResult single = synth_radome(p);
    p.inner_wall_mm = kWall;
    const SynthResult r = synth_radome(p);
    // The outer skin is the same, point for point.
    ASSERT_GE(r.cloud.size(), single.cloud.size());
    ASSERT_EQ(r.truth.surface_points, single.truth.surface_points);
    for (std::size_t i = 0; i < single.truth.surface_points; ++i) {
      ASSERT_EQ(r.cloud.positions[i], single.cloud.positions[i]);
      ASSERT_EQ(r.cloud.normals[i], single.cloud.normals[i]);
      ASSERT_EQ(r.label[i], 0);
    }
    EXPECT_EQ(r.truth.inner_wall_mm, kWall);
    EXPECT_EQ(r.cloud.size(), r.truth.surface_points + r.truth.inner_points + r.truth.rim_points);
    // The inner skin's area is a little less than the outer's (same density): between 85 and 100 %.
    EXPECT_GT(r.truth.inner_points, 0.85 * static_cast<double>(r.truth.surface_points));
    EXPECT_LT(r.truth.inner_points, r.truth.surface_points);
    const double R = 0.5 * s.diameter_mm;
    const double ri = r.truth.inner_base_radius_mm;
    // The rim face's inner edge is where the inner skin meets the base plane: at the wall's distance.
    EXPECT_LE(ri, R - kWall + 1e-6);
    EXPECT_NEAR(s.distance_to_surface(Eigen::Vector3d(ri, 0, 0)), kWall, 1e-3);
    // The rim face's share of the points is its area's share: pi (R^2 - ri^2) / outer area.
    const double rim_expected = kPi * (R * R - ri * ri) / s.area_mm2() * 20000;
    EXPECT_NEAR(static_cast<double>(r.truth.rim_points), rim_expected, 1.0);
    for (std::size_t i = r.truth.surface_points; i < r.cloud.size(); ++i) {
      ASSERT_EQ(r.label[i], 3);
      const Eigen::Vector3d q = to_shape(r.truth, r.cloud.positions[i]);
      const Eigen::Vector3d n = r.truth.pose.linear().transpose() * r.cloud.normals[i].cast<double>();
      const double rho = std::hypot(q.x(), q.y());
      if (i < r.truth.surface_points + r.truth.inner_points) {
        // At the wall's distance from the outer surface (float positions: 1e-3 mm), inside it,
        // above the base plane, the normal facing the cavity (towards the axis or down).
        ASSERT_NEAR(s.distance_to_surface(q), kWall, 2e-3) << q.transpose();
        ASSERT_LT(rho, s.radius_at(q.z()));
        ASSERT_GE(q.z(), -1e-3);
        const Eigen::Vector3d no = s.normal_at(s.closest_point(q));
        ASSERT_LT((n + no).norm(), 1e-4);  // the inner normal is minus the outer one
      } else {
        ASSERT_NEAR(q.z(), 0.0, 1e-3);
        ASSERT_GE(rho, ri - 1e-3);
        ASSERT_LE(rho, R + 1e-3);
        ASSERT_NEAR(n.z(), -1.0, 1e-6);
      }
    }
  }
}

TEST(SynthHollow, DeterministicAndFlippedApexDown) {
  SynthParams p = params_for(make_shape(RadomeShapeKind::tangent_ogive, 1.2), 20000);
  p.inner_wall_mm = 10;
  p.noise_mm = 0.3;
  p.views = 3;
  p.stand = true;
  const SynthResult a = synth_radome(p);
  set_thread_count(1);
  const SynthResult one = synth_radome(p);
  set_thread_count(0);
  EXPECT_EQ(a.cloud.positions, one.cloud.positions);
  EXPECT_EQ(a.cloud.normals, one.cloud.normals);
  EXPECT_EQ(a.label, one.label);
  // Labels in order: outer, inner + rim, stand.
  const auto count = [&](std::uint8_t l) { return static_cast<std::size_t>(std::count(a.label.begin(), a.label.end(), l)); };
  EXPECT_EQ(count(3), a.truth.inner_points + a.truth.rim_points);
  EXPECT_EQ(count(2), a.truth.stand_points);
  // Apex down: the same points turned 180 deg about x (identity pose): z -> -z, y -> -y.
  p.flip = true;
  const SynthResult f = synth_radome(p);
  ASSERT_EQ(f.cloud.size(), a.cloud.size());
  EXPECT_TRUE(f.truth.flip);
  for (std::size_t i = 0; i < a.cloud.size(); i += 97) {
    EXPECT_EQ(f.cloud.positions[i].x(), a.cloud.positions[i].x());
    EXPECT_NEAR(f.cloud.positions[i].y(), -a.cloud.positions[i].y(), 1e-3);
    EXPECT_NEAR(f.cloud.positions[i].z(), -a.cloud.positions[i].z(), 1e-3);
    // The truth pose includes the flip: it maps the shape point back exactly.
    EXPECT_NEAR((to_shape(f.truth, f.cloud.positions[i]) - to_shape(a.truth, a.cloud.positions[i])).norm(), 0.0, 2e-3);
  }
  // The apex is the lowest point of the flipped scan.
  float zmin = 1e9f;
  for (std::size_t i = 0; i < f.cloud.size(); ++i)
    if (f.label[i] == 0) zmin = std::min(zmin, f.cloud.positions[i].z());
  EXPECT_LT(zmin, -0.99 * p.shape.length_mm);
  // The truth file records both.
  test::TempDir dir;
  write_file_atomic(dir / "h.truth.json", truth_to_json(f.truth, p));
  const SynthTruth t = read_truth(dir / "h.truth.json");
  EXPECT_TRUE(t.flip);
  EXPECT_EQ(t.inner_wall_mm, 10.0);
  EXPECT_EQ(t.inner_points, f.truth.inner_points);
  EXPECT_EQ(t.rim_points, f.truth.rim_points);
  EXPECT_EQ(t.inner_base_radius_mm, f.truth.inner_base_radius_mm);
  EXPECT_EQ(t.pose.matrix(), f.truth.pose.matrix());
  // Bad walls are errors.
  p.inner_wall_mm = -1;
  EXPECT_THROW(synth_radome(p), Error);
  p.inner_wall_mm = 200;  // a quarter of the radius 540 mm is 135
  EXPECT_THROW(synth_radome(p), Error);
}

namespace cleanpath {
namespace {
// The fixture (issue 26): a ring 1.04 R on a table 1.6 R across, at the part's density, label 2, on
// the analytic geometry; with one station only what it sees (its side of the ring and table).
TEST(SynthFixture, RingAndTableAtThePartsDensitySeenFromTheStations) {
  SynthParams sp;
  sp.points = 40000;
  sp.fixture_mm = 60;
  const SynthResult all = synth_radome(sp);
  const double R = 0.5 * sp.shape.diameter_mm;
  std::size_t fixture = 0;
  for (std::size_t i = 0; i < all.cloud.size(); ++i) {
    if (all.label[i] != 2) continue;
    ++fixture;
    const Eigen::Vector3f p = all.cloud.positions[i];
    const double r = std::hypot(p.x(), p.y());
    const bool wall = std::abs(r - 1.04 * R) < 1e-3 && p.z() <= 0 && p.z() >= -60;
    const bool top = std::abs(p.z()) < 1e-4 && r >= R - 1e-3 && r <= 1.04 * R + 1e-3;
    const bool table = std::abs(p.z() + 60) < 1e-4 && r >= 1.04 * R - 1e-3 && r <= 1.6 * R + 1e-3;
    EXPECT_TRUE(wall || top || table) << p.transpose();
  }
  EXPECT_EQ(fixture, all.truth.stand_points);
  // The part's density: the fixture's area over the lateral area, times the points.
  const double a_fix = 2 * std::numbers::pi * 1.04 * R * 60 + std::numbers::pi * (1.6 * 1.6 - R * R / (R * R)) * R * R;
  const double expected = static_cast<double>(sp.points) * a_fix / sp.shape.area_mm2();
  EXPECT_NEAR(static_cast<double>(fixture), expected, 0.02 * expected);
  // One station (at +x, in the shape frame with the identity pose): the ring's far side is unseen
  // (the table is seen nearly all round: the part's shadow is not cast, synth.hpp).
  sp.views = 1;
  const SynthResult one = synth_radome(sp);
  EXPECT_LT(one.truth.stand_points, fixture);
  std::size_t wall = 0;
  for (std::size_t i = 0; i < one.cloud.size(); ++i) {
    const Eigen::Vector3f p = one.cloud.positions[i];
    if (one.label[i] != 2 || std::abs(std::hypot(p.x(), p.y()) - 1.04 * R) > 1e-3) continue;
    ++wall;
    EXPECT_GT(p.x(), 0.0f) << p.transpose();  // facing the station
  }
  EXPECT_GT(wall, 100u);
}
}  // namespace
}  // namespace cleanpath
