// Coverage and the safety gate on surfaces whose answer is known by construction.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>

#include "cleanpath/verify/coverage.hpp"
#include "cleanpath/verify/validation.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = std::numbers::pi;

/// A cylinder r = 450 mm, z in [z0, z1], points every ~3 mm.
PointCloud cylinder(double z0, double z1) {
  PointCloud c;
  const double r = 450, step = 3;
  const int na = static_cast<int>(2 * kPi * r / step);
  for (double z = z0; z <= z1 + 1e-9; z += step)
    for (int k = 0; k < na; ++k) {
      const double a = 2 * kPi * k / na;
      c.positions.emplace_back(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)), static_cast<float>(z));
    }
  return c;
}

/// A closed ring of targets at height z: focus on the cylinder, tool z = -n, x along +azimuth.
Path ring(double z, double L, int n) {
  Path p;
  for (int k = 0; k <= n; ++k) {
    const double a = 2 * kPi * k / n;
    const Eigen::Vector3d nrm(std::cos(a), std::sin(a), 0);
    Eigen::Matrix3d r;
    r.col(2) = -nrm;
    r.col(0) = Eigen::Vector3d(-std::sin(a), std::cos(a), 0);
    r.col(1) = r.col(2).cross(r.col(0));
    Target t;
    t.focus = 450 * nrm + Eigen::Vector3d(0, 0, z);
    t.position = t.focus + L * nrm;
    t.orientation = Eigen::Quaterniond(r);
    t.kind = TargetKind::clean;
    t.laser = k > 0;
    t.speed_mm_s = 14;
    p.targets.push_back(t);
  }
  return p;
}

TEST(Coverage, OneRingCoversItsBandOnACylinder) {
  const PointCloud c = cylinder(0, 200);
  const NeighbourIndex index(c);
  CoverageParams p;  // h = 100: the band z in [50, 150]
  const CoverageResult r = simulate_coverage(c, index, ring(100, 300, 283), p);
  std::size_t in_band = 0, in_band_covered = 0, outside_covered = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double z = c.positions[i].z();
    if (std::fabs(z - 100) < 45) {  // well inside: within the incidence limit (atan(45/300) = 8.5 deg)
      ++in_band;
      in_band_covered += r.count[i] > 0;
    } else if (std::fabs(z - 100) > 54) {  // a point's colour is its nearest model sample's (3 mm apart)
      outside_covered += r.count[i] > 0;
    }
  }
  EXPECT_EQ(in_band_covered, in_band);
  EXPECT_EQ(outside_covered, 0u);
  EXPECT_NEAR(r.coverage_fraction, 0.5, 0.03);
  EXPECT_LT(r.standoff_error_mm.max, 0.05);
  EXPECT_LT(r.incidence_deg.max, 0.5);
}

TEST(Coverage, TwoRingsOverlapAndAGapIsMeasured) {
  const PointCloud c = cylinder(0, 400);
  const NeighbourIndex index(c);
  CoverageParams p;
  p.max_incidence_rad = 89 * kPi / 180;
  Path path = ring(100, 300, 283);
  const Path second = ring(180, 300, 283);  // bands [50,150] and [130,230]: 20 mm overlap
  path.targets.push_back(second.targets.front());
  path.targets.back().laser = false;
  for (std::size_t k = 1; k < second.targets.size(); ++k) path.targets.push_back(second.targets[k]);
  const CoverageResult r = simulate_coverage(c, index, path, p);
  std::size_t twice = 0, band = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double z = c.positions[i].z();
    if (z > 133 && z < 147) ++band, twice += r.count[i] == 2;
  }
  EXPECT_EQ(twice, band);
  // Uncovered: z < 50 (50 mm) and z > 230 (170 mm): the largest gap is about 2 x 170 / 2 ... the
  // farthest uncovered point is 170 mm from a covered one, so max_gap = 2 x 170.
  EXPECT_NEAR(r.max_gap_mm, 2 * 170, 2 * 3.5);
}

// The largest gap against a brute-force oracle: narrow gaps (8-12 mm, most samples' nearest covered
// sample among their 32 nearest samples) and samples deeper in them (the fallback index), exactly.
TEST(Coverage, LargestGapEqualsTheBruteForceNearestCoveredSample) {
  const PointCloud c = cylinder(0, 230);
  const NeighbourIndex index(c);
  CoverageParams p;
  p.max_incidence_rad = 89 * kPi / 180;
  Path path = ring(60, 300, 283);  // band [10, 110]
  const Path second = ring(168, 300, 283);  // band [118, 218]
  path.targets.push_back(second.targets.front());
  path.targets.back().laser = false;
  for (std::size_t k = 1; k < second.targets.size(); ++k) path.targets.push_back(second.targets[k]);
  const CoverageResult r = simulate_coverage(c, index, path, p);
  const SurfaceSamples& ss = r.samples;
  ASSERT_EQ(r.sample_count.size(), ss.positions.size());
  // Pruned brute force: every covered sample within 15 mm of an uncovered one is inside the z and
  // arc window, so the pruned minimum is the true one wherever it is below 15 mm (asserted).
  std::vector<std::size_t> covered;
  for (std::size_t i = 0; i < ss.positions.size(); ++i)
    if (r.sample_count[i] > 0) covered.push_back(i);
  ASSERT_FALSE(covered.empty());
  double worst = 0;
  std::size_t uncovered = 0;
  for (std::size_t i = 0; i < ss.positions.size(); ++i) {
    if (r.sample_count[i] > 0 || !ss.measured[i]) continue;
    ++uncovered;
    const Eigen::Vector3d q = ss.positions[i].cast<double>();
    double best = 1e300;
    for (const std::size_t j : covered) {
      const Eigen::Vector3d d = ss.positions[j].cast<double>() - q;
      if (std::fabs(d.z()) > 15 || std::fabs(d.x()) > 15 || std::fabs(d.y()) > 15) continue;
      best = std::min(best, d.squaredNorm());
    }
    ASSERT_LT(best, 15.0 * 15.0) << "sample " << i << " is farther than the window from any covered one";
    worst = std::max(worst, std::sqrt(best));
  }
  ASSERT_GT(uncovered, 1000u);
  EXPECT_NEAR(r.max_gap_mm, 2 * worst, 1e-6);
  EXPECT_GT(r.max_gap_mm, 2 * 8.0);  // the bottom band z < 10 mm: about 2 x 10 mm
  EXPECT_LT(r.max_gap_mm, 2 * 13.0);
}

// The swept line on a cone (a straight meridian: every point of the 100 mm line is in focus and at 0
// degrees): a ring of targets 40 mm apart must cover the whole band |s - s0| < h/2 - 1 mm (the
// across-track limit is taken in each move's midpoint frame) and nothing beyond h/2 + 1 mm. The
// line is where the head puts it at each target, so consecutive moves meet on one plane: with the
// chord's own end planes instead, the wedge inside every turn (sin(slope) x s x turn angle, 1.6 mm
// at the line's end here) went uncovered, which cost the plans 6-13 points of coverage.
TEST(Coverage, TheSweptLineLeavesNoWedgesInsideTheTurnsOfACone) {
  const double slope = 60 * kPi / 180;  // wall angle from the axis' normal plane
  const double r0 = 400, s0 = 150;      // base radius; the ring's meridian position
  const auto at = [&](double sm, double a) {
    const double r = r0 - sm * std::cos(slope), z = sm * std::sin(slope);
    return Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z);
  };
  const auto normal = [&](double a) {
    return Eigen::Vector3d(std::sin(slope) * std::cos(a), std::sin(slope) * std::sin(a), std::cos(slope));
  };
  PointCloud samples;
  std::vector<double> sv;
  for (double sm = 60; sm <= 240; sm += 1.0) {
    const double r = r0 - sm * std::cos(slope);
    const int na = static_cast<int>(2 * kPi * r / 2.0);
    for (int k = 0; k < na; ++k) {
      const double a = 2 * kPi * k / na;
      samples.positions.push_back(at(sm, a).cast<float>());
      samples.normals.push_back(normal(a).cast<float>());
      sv.push_back(sm);
    }
  }
  const double rr = r0 - s0 * std::cos(slope);
  const int n = static_cast<int>(std::ceil(2 * kPi * rr / 40));
  Path p;
  for (int k = 0; k <= n; ++k) {
    const double a = 2 * kPi * k / n;
    Eigen::Matrix3d r;
    r.col(2) = -normal(a);
    r.col(0) = Eigen::Vector3d(-std::sin(a), std::cos(a), 0);
    r.col(1) = r.col(2).cross(r.col(0));
    Target t;
    t.focus = at(s0, a);
    t.position = t.focus - 300 * r.col(2);
    t.orientation = Eigen::Quaterniond(r);
    t.kind = TargetKind::clean;
    t.laser = k > 0;
    p.targets.push_back(t);
  }
  const NeighbourIndex index(samples);
  const std::vector<std::uint16_t> cnt = footprint_counts(samples, index, p, CoverageParams{});
  std::size_t inside = 0, missed = 0, beyond = 0, twice = 0;
  for (std::size_t i = 0; i < sv.size(); ++i) {
    const double d = std::fabs(sv[i] - s0);
    if (d < 49) ++inside, missed += cnt[i] == 0, twice += cnt[i] > 1;
    if (d > 51) beyond += cnt[i] > 0;
  }
  EXPECT_GT(inside, 20000u);
  EXPECT_EQ(missed, 0u) << missed << " of " << inside << " samples of the band are not covered";
  EXPECT_EQ(twice, 0u) << "one pass counts once";
  EXPECT_EQ(beyond, 0u);
}

TEST(SafetyGate, FlagsStandoffIncidenceClearanceAndWorkspace) {
  const PointCloud c = cylinder(0, 200);
  const NeighbourIndex index(c);
  Path path = ring(100, 300, 60);
  std::vector<double> standoff(path.targets.size(), 0.0), incidence(path.targets.size(), 0.0);
  SafetyParams sp;
  EXPECT_TRUE(check_plan(c, index, path, standoff, incidence, {}, Eigen::Isometry3d::Identity(), sp).ok());
  standoff[3] = 1.5;     // beyond 1 mm
  incidence[4] = 12;     // beyond 10 deg
  // Target 5: the head pushed towards the part (tool point 10 mm from the surface).
  path.targets[5].position = path.targets[5].focus - 10 * path.targets[5].tool_axis();
  path.targets[6].position.x() = NAN;
  sp.workspace = WorkspaceBox{Eigen::Vector3d(-2000, -2000, -2000), Eigen::Vector3d(2000, 2000, 2000)};
  path.targets[7].position += Eigen::Vector3d(0, 0, 5000);
  const SafetyReport rep = check_plan(c, index, path, standoff, incidence, {}, Eigen::Isometry3d::Identity(), sp);
  std::map<std::size_t, std::string> by;
  for (const Violation& v : rep.violations) by[v.target] += v.check + " ";
  EXPECT_NE(by[3].find("standoff"), std::string::npos);
  EXPECT_NE(by[4].find("incidence"), std::string::npos);
  EXPECT_NE(by[5].find("clearance"), std::string::npos);
  EXPECT_NE(by[6].find("finite"), std::string::npos);
  EXPECT_NE(by[7].find("workspace"), std::string::npos);
  EXPECT_EQ(by.size(), 5u) << rep.summary();
}

}  // namespace
}  // namespace cleanpath
