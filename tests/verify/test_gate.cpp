// The safety gate's rules, each with a negative control either side of its limit, on a part whose
// surface is known exactly (the simulator's hemisphere, noise free, in its own frame = the part frame).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/verify/coverage.hpp"
#include "cleanpath/verify/validation.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kL = 300;  // focal distance

struct Part {
  RadomeShape shape;
  PointCloud cloud;
  std::unique_ptr<NeighbourIndex> index;
  std::unique_ptr<SurfaceModel> model;
};

/// A 900 mm hemisphere-like dome (ellipsoid 450 x 900), 100 k noise-free points, optionally with a
/// hole of hole_mm radius around hole_centre.
std::unique_ptr<Part> make_part(double hole_mm = 0, Eigen::Vector3d hole_centre = Eigen::Vector3d::Zero()) {
  auto p = std::make_unique<Part>();
  SynthParams sp;
  sp.shape.kind = RadomeShapeKind::ellipsoid;
  sp.shape.length_mm = 450;
  sp.shape.diameter_mm = 900;
  sp.points = 100000;
  p->shape = sp.shape;
  const SynthResult s = synth_radome(sp);
  for (const auto& q : s.cloud.positions)
    if (hole_mm <= 0 || (q.cast<double>() - hole_centre).norm() > hole_mm) p->cloud.positions.push_back(q);
  p->index = std::make_unique<NeighbourIndex>(p->cloud);
  p->model = std::make_unique<SurfaceModel>(p->cloud, *p->index);
  return p;
}

/// A clean, laser-on target aiming at the true surface point at (azimuth a, height z): focus on the
/// surface, tool z = -n, x along +azimuth.
Target aim(const RadomeShape& shape, double a, double z) {
  const double rho = shape.radius_at(z);
  const Eigen::Vector3d p(rho * std::cos(a), rho * std::sin(a), z);
  const Eigen::Vector3d n = shape.normal_at(p);
  Eigen::Matrix3d r;
  r.col(2) = -n;
  r.col(0) = (Eigen::Vector3d(-std::sin(a), std::cos(a), 0) - Eigen::Vector3d(-std::sin(a), std::cos(a), 0).dot(n) * n).normalized();
  r.col(1) = r.col(2).cross(r.col(0));
  Target t;
  t.focus = p;
  t.position = p + kL * n;
  t.orientation = Eigen::Quaterniond(r).normalized();
  t.kind = TargetKind::clean;
  t.laser = true;
  t.speed_mm_s = 14;
  return t;
}

/// A ring of laser-on targets at height z.
Path ring(const RadomeShape& shape, double z, int n) {
  Path path;
  for (int k = 0; k <= n; ++k) {
    Target t = aim(shape, 2 * kPi * k / n, z);
    t.laser = k > 0;
    path.targets.push_back(t);
  }
  return path;
}

struct Judged {
  CoverageResult cov;
  SafetyReport rep;
  std::map<std::size_t, std::string> by;  // target -> "check check ..."
};

Judged judge(const Part& part, const Path& path, SafetyParams sp = {}, const std::vector<TargetRobotCheck>& robot = {},
             const std::vector<std::uint8_t>* measured_override = nullptr) {
  Judged j;
  j.cov = simulate_coverage(part.cloud, *part.model, path, CoverageParams{});
  j.rep = check_plan(part.cloud, *part.index, path, j.cov.target_standoff_mm, j.cov.target_incidence_deg, robot,
                     Eigen::Isometry3d::Identity(), sp, part.model.get(),
                     measured_override ? measured_override : &j.cov.target_measured);
  for (const Violation& v : j.rep.violations) j.by[v.target] += v.check + " ";
  return j;
}

bool has(const Judged& j, std::size_t target, const std::string& check) {
  const auto it = j.by.find(target);
  return it != j.by.end() && it->second.find(check + " ") != std::string::npos;
}

const Part& dome() {
  static const std::unique_ptr<Part> p = make_part();
  return *p;
}

TEST(Gate, ACorrectRingPasses) {
  const Judged j = judge(dome(), ring(dome().shape, 150, 48));
  EXPECT_TRUE(j.rep.ok()) << j.rep.summary() << (j.rep.violations.empty() ? "" : " first: " + j.rep.violations[0].detail);
  EXPECT_LT(j.cov.standoff_error_mm.max, 0.3);  // the model of a noise-free scan
  EXPECT_LT(j.cov.incidence_deg.max, 0.5);
}

TEST(Gate, StandoffIsJudgedOnBothSidesOfTheTolerance) {
  Path path = ring(dome().shape, 150, 48);
  const double moves[] = {+1.5, -1.5, +0.8, -0.8};  // tolerance 1.0 mm: off the part, into it, inside the band
  for (int k = 0; k < 4; ++k) {
    Target& t = path.targets[static_cast<std::size_t>(5 + 5 * k)];
    const Eigen::Vector3d n = -t.tool_axis();
    t.focus += moves[k] * n;
    t.position += moves[k] * n;
  }
  const Judged j = judge(dome(), path);
  EXPECT_TRUE(has(j, 5, "standoff"));
  EXPECT_TRUE(has(j, 10, "standoff"));  // focal point inside the part: must not pass
  EXPECT_FALSE(has(j, 15, "standoff"));
  EXPECT_FALSE(has(j, 20, "standoff"));
  EXPECT_NEAR(j.cov.target_standoff_mm[5], 1.5, 0.3);
  EXPECT_NEAR(j.cov.target_standoff_mm[10], -1.5, 0.3);
}

TEST(Gate, IncidenceEitherSideOfTheLimit) {
  Path path = ring(dome().shape, 150, 48);
  // Tilt the tool about its x axis through the focal point by 9.5 and 10.5 deg (limit 10).
  const double tilts[] = {9.5, 10.5};
  for (int k = 0; k < 2; ++k) {
    Target& t = path.targets[static_cast<std::size_t>(7 + 10 * k)];
    const Eigen::Matrix3d r = t.orientation.toRotationMatrix();
    const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(tilts[k] * kPi / 180, r.col(0))) * t.orientation;
    t.orientation = q.normalized();
    t.position = t.focus - kL * t.tool_axis();
  }
  const Judged j = judge(dome(), path);
  EXPECT_FALSE(has(j, 7, "incidence"));
  EXPECT_TRUE(has(j, 17, "incidence"));
  EXPECT_NEAR(j.cov.target_incidence_deg[7], 9.5, 0.4);
  EXPECT_NEAR(j.cov.target_incidence_deg[17], 10.5, 0.4);
}

TEST(Gate, UnreachableAndOutOfLimitTargetsAreRefused) {
  const Path path = ring(dome().shape, 150, 24);
  std::vector<TargetRobotCheck> robot(path.targets.size());
  robot[3].reachable = false;
  robot[4].within_limits = false;
  const Judged j = judge(dome(), path, {}, robot);
  EXPECT_TRUE(has(j, 3, "reach"));
  EXPECT_TRUE(has(j, 4, "limits"));
  EXPECT_FALSE(has(j, 5, "reach"));
  EXPECT_FALSE(has(j, 5, "limits"));
  EXPECT_EQ(j.rep.violations.size(), 2u) << j.rep.summary();
}

TEST(Gate, ATargetWithNoStandoffIsAViolationNotAPass) {
  const Path path = ring(dome().shape, 150, 24);
  std::vector<double> standoff(path.targets.size(), 0.0), incidence(path.targets.size(), 0.0);
  standoff[6] = std::numeric_limits<double>::quiet_NaN();
  const SafetyReport rep = check_plan(dome().cloud, *dome().index, path, standoff, incidence, {},
                                      Eigen::Isometry3d::Identity(), SafetyParams{});
  ASSERT_EQ(rep.violations.size(), 1u);
  EXPECT_EQ(rep.violations[0].target, 6u);
  EXPECT_EQ(rep.violations[0].check, "standoff");
}

TEST(Gate, FocalPointsDeepInsideOrFarOffThePartAreRefused) {
  // Every focal point moved 5 and 30 mm into the part and 5 and 30 mm off it: every laser-on target fails.
  for (const double move : {-30.0, -5.0, 5.0, 30.0}) {
    Path path = ring(dome().shape, 200, 36);
    for (Target& t : path.targets) {
      const Eigen::Vector3d n = -t.tool_axis();
      t.focus += move * n;
      t.position += move * n;
    }
    const Judged j = judge(dome(), path);
    for (std::size_t i = 1; i < path.targets.size(); ++i) EXPECT_TRUE(has(j, i, "standoff")) << move << " mm, target " << i;
    if (move <= -30) {
      EXPECT_TRUE(has(j, 3, "beam")) << "a focal point 30 mm behind the shell is fired through it";
    }
    if (move > 0) {
      EXPECT_FALSE(has(j, 3, "beam"));
    }
  }
}

TEST(Gate, TheHeadInsideThePartIsRefusedWhereTheScanHasNoPoints) {
  // A hole of 160 mm radius in the scan around the aim point; the head pushed to 10 mm from the
  // (true, bridged) surface. No scan point is near the head: only the model can see it.
  const double a = 0.3, z = 150;
  const double rho = RadomeShape{RadomeShapeKind::ellipsoid, 450, 900}.radius_at(z);
  const auto part = make_part(160, Eigen::Vector3d(rho * std::cos(a), rho * std::sin(a), z));
  Path path;
  path.targets.push_back(aim(part->shape, a - 0.05, z));
  path.targets.back().laser = false;
  Target t = aim(part->shape, a, z);
  t.position = t.focus - 10 * t.tool_axis();
  path.targets.push_back(t);
  SafetyParams sp;
  const Judged j = judge(*part, path, sp);
  EXPECT_TRUE(has(j, 1, "clearance")) << j.rep.summary();
  // The same target with the head at the focal distance passes the clearance check.
  path.targets[1] = aim(part->shape, a, z);
  const Judged ok = judge(*part, path, sp);
  EXPECT_FALSE(has(ok, 1, "clearance")) << ok.rep.summary();
}

TEST(Gate, LaserOverUnscannedSurfaceFollowsThePolicy) {
  const Path path = ring(dome().shape, 150, 24);
  std::vector<std::uint8_t> measured(path.targets.size(), 1);
  measured[8] = 0;   // laser on over unscanned surface
  measured[0] = 0;   // the first target: laser off
  const Judged j = judge(dome(), path, {}, {}, &measured);
  EXPECT_TRUE(has(j, 8, "unscanned"));
  EXPECT_FALSE(has(j, 0, "unscanned"));
  SafetyParams revolve;
  revolve.allow_unmeasured = true;
  const Judged r = judge(dome(), path, revolve, {}, &measured);
  EXPECT_FALSE(has(r, 8, "unscanned"));
}

// The footprint's own limits: depth of focus 2 mm and incidence 10 deg, either side.
TEST(Footprint, DepthOfFocusAndIncidenceEitherSideOfTheLimit) {
  // One step-mode field 100 x 100 at the origin, beam along -z onto the plane z = 0.
  Path path;
  Target t;
  t.focus = Eigen::Vector3d::Zero();
  t.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()));  // tool z = -z
  t.position = t.focus - kL * t.tool_axis();
  t.kind = TargetKind::clean;
  t.dwell_s = 1;
  t.fine = true;
  t.speed_mm_s = 100;
  path.targets.push_back(t);
  PointCloud s;
  auto add = [&](double x, double z, double tilt_deg) {
    s.positions.emplace_back(static_cast<float>(x), 0.f, static_cast<float>(z));
    const double a = tilt_deg * kPi / 180;
    s.normals.emplace_back(static_cast<float>(std::sin(a)), 0.f, static_cast<float>(std::cos(a)));
  };
  add(-30, 1.9, 0);   // 0: in focus
  add(-20, 2.1, 0);   // 1: out of focus
  add(-10, -1.9, 0);  // 2: in focus (below)
  add(0, -2.1, 0);    // 3: out
  add(10, 0, 9.9);    // 4: within the incidence limit
  add(20, 0, 10.1);   // 5: beyond it
  add(49, 0, 0);      // 6: inside the field
  add(51, 0, 0);      // 7: outside it
  const NeighbourIndex idx(s);
  CoverageParams cp;
  cp.mode = CleaningMode::step;
  const auto c = footprint_counts(s, idx, path, cp);
  EXPECT_EQ(c[0], 1);
  EXPECT_EQ(c[1], 0);
  EXPECT_EQ(c[2], 1);
  EXPECT_EQ(c[3], 0);
  EXPECT_EQ(c[4], 1);
  EXPECT_EQ(c[5], 0);
  EXPECT_EQ(c[6], 1);
  EXPECT_EQ(c[7], 0);
}

// The model itself against the analytic surface: distances, normals and inside/outside.
TEST(SurfaceModel, MatchesTheAnalyticSurface) {
  const Part& p = dome();
  double worst_d = 0, worst_n = 0;
  for (int k = 0; k < 200; ++k) {
    const double a = 0.1 + 2 * kPi * k / 200, z = 5 + 440.0 * ((k * 37) % 200) / 200;
    const double rho = p.shape.radius_at(z);
    const Eigen::Vector3d s(rho * std::cos(a), rho * std::sin(a), z);
    const Eigen::Vector3d n = p.shape.normal_at(s);
    for (const double off : {-20.0, 0.0, 20.0, 300.0}) {
      const SurfaceModel::Projection pr = p.model->project(s + off * n);
      worst_d = std::max(worst_d, std::fabs(pr.signed_distance - off));
      worst_n = std::max(worst_n, std::acos(std::clamp(pr.normal.dot(n), -1.0, 1.0)) * 180 / kPi);
      if (off != 0) {
        EXPECT_EQ(p.model->inside(s + off * n), off < 0) << "a " << a << " z " << z << " off " << off;
      }
    }
  }
  EXPECT_LT(worst_d, 0.3);  // mm: the scan is noise free; the fit's own error
  EXPECT_LT(worst_n, 1.0);  // deg
  EXPECT_NEAR(p.model->sample(3).total_area_mm2, p.shape.area_mm2(), 0.005 * p.shape.area_mm2());
}

}  // namespace
}  // namespace cleanpath

namespace cleanpath {
namespace {

// The support map takes back dropped points that lie on the part (the outlier removal thins a clean
// scan's sparse patches), and only those: a 40 mm hole, refilled with true surface points, is
// measured again; refilled with points 5 mm off the surface (an outlier sheet, twice the depth of
// focus), it stays a gap.
TEST(SurfaceModel, SupportTakesBackDroppedPointsOnThePartOnly) {
  const double a = 0.7, z = 200;
  const auto probe = [&](const Part& p) {
    const double rho = p.shape.radius_at(z);
    return Eigen::Vector3d(rho * std::cos(a), rho * std::sin(a), z);
  };
  RadomeShape shape;
  shape.kind = RadomeShapeKind::ellipsoid;
  shape.length_mm = 450;
  shape.diameter_mm = 900;
  const double rho = shape.radius_at(z);
  const Eigen::Vector3d centre(rho * std::cos(a), rho * std::sin(a), z);
  const auto part = make_part(40, centre);
  ASSERT_FALSE(part->model->measured(part->model->project(probe(*part))));
  // The hole's points: true surface samples within 40 mm of the centre, on it or 5 mm outside.
  const ShapeSamples ss = sample_shape(shape, 2.0);
  std::vector<Eigen::Vector3f> on, off;
  for (std::size_t i = 0; i < ss.positions.size(); ++i) {
    if ((ss.positions[i] - centre).norm() > 40) continue;
    on.push_back(ss.positions[i].cast<float>());
    off.push_back((ss.positions[i] + 5.0 * ss.normals[i]).cast<float>());
  }
  ASSERT_GT(on.size(), 100u);
  EXPECT_EQ(part->model->add_support(off), 0u);
  EXPECT_FALSE(part->model->measured(part->model->project(probe(*part))));
  EXPECT_EQ(part->model->add_support(on), on.size());
  EXPECT_TRUE(part->model->measured(part->model->project(probe(*part))));
}

}  // namespace
}  // namespace cleanpath
