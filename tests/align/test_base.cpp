// The base rim (align/base.hpp, issue 26) against the simulator's truth: the rim found from the skin
// alone, what lies below it (outliers, a fixture ring, a table) removed and never planned, and the
// plan at the rim judged on the TRUE surface: standoff and tool axis, no focal point below the true
// base, no sliver rings, the bottom band covered as reported.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "cleanpath/align/base.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "support/true_surface.hpp"

namespace cleanpath {
namespace {

SynthParams ogive(double outliers, double fixture_mm, const char* pose) {
  SynthParams sp;
  sp.shape.kind = RadomeShapeKind::tangent_ogive;
  sp.shape.length_mm = 1200;
  sp.shape.diameter_mm = 900;
  sp.points = 100000;
  sp.views = 4;
  sp.noise_mm = 0.3;
  sp.outliers = outliers;
  sp.holes = 2;
  sp.fixture_mm = fixture_mm;
  sp.pose = pose;
  return sp;
}

// In the shape frame (the pose identity: the part frame up to the base estimate) the rim is z = 0.
TEST(BaseFit, FindsTheRimUnderOutliersAndFlyingPixels) {
  const SynthResult s = synth_radome(ogive(0.02, 0, "identity"));
  const BaseFit b = fit_base(s.cloud);
  ASSERT_TRUE(b.found);
  EXPECT_NEAR(b.rim_z, 0.0, 0.5);  // the lowest skin points lie within noise of the true base
  EXPECT_NEAR(b.rim_radius_mm, 450.0, 1.0);
  EXPECT_LT(b.tilt_deg, 0.2);
  EXPECT_EQ(b.sectors, 36);
  std::size_t skin_lost = 0, skin = 0, below_kept = 0;
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    const float z = s.cloud.positions[i].z();
    if (s.label[i] == 0) skin += 1, skin_lost += !b.keep[i];
    // Nothing more than the cut below the true base stays (an outlier under the rim).
    if (z < -b.below_mm - 1e-3) below_kept += b.keep[i];
  }
  EXPECT_EQ(below_kept, 0u);
  EXPECT_LT(static_cast<double>(skin_lost), 1e-3 * static_cast<double>(skin));
}

TEST(BaseFit, AFixtureRingAndTableAreNotThePart) {
  const SynthResult s = synth_radome(ogive(0.01, 60, "identity"));
  const BaseFit b = fit_base(s.cloud);
  ASSERT_TRUE(b.found);
  EXPECT_NEAR(b.rim_z, 0.0, 0.5);
  std::size_t fixture = 0, fixture_kept = 0, skin = 0, skin_lost = 0;
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    if (s.label[i] == 2) {
      ++fixture;
      // Kept only where it cannot be told from the skin: the ring's top face within the wall's
      // tolerance of the rim (a few mm of annulus at z = 0).
      if (b.keep[i]) {
        ++fixture_kept;
        EXPECT_LT(std::abs(s.cloud.positions[i].z()), 1.5);
      }
    }
    if (s.label[i] == 0) skin += 1, skin_lost += !b.keep[i];
  }
  ASSERT_GT(fixture, 10000u);
  EXPECT_LT(static_cast<double>(fixture_kept), 0.02 * static_cast<double>(fixture));
  EXPECT_LT(static_cast<double>(skin_lost), 1e-3 * static_cast<double>(skin));
  EXPECT_GT(b.removed_depth_mm, 55.0);
}

// A stand's plate 10 mm under the rim (0.85 R .. 1.15 R: some of it at the wall's radius in every
// sector), too sparse for the outer-skin step's stand removal: the rim is where the skin ends, not
// the plate (the per-sector descent stops at the gap between them).
TEST(BaseFit, AStandPlateUnderTheRimIsNotTheRim) {
  SynthParams sp = ogive(0, 0, "identity");
  sp.stand = true;
  sp.stand_fraction = 0.008;
  const SynthResult s = synth_radome(sp);
  const BaseFit b = fit_base(s.cloud);
  ASSERT_TRUE(b.found);
  EXPECT_NEAR(b.rim_z, 0.0, 0.5);
  std::size_t stand = 0, stand_kept = 0;
  for (std::size_t i = 0; i < s.cloud.size(); ++i)
    if (s.label[i] == 2) ++stand, stand_kept += b.keep[i];
  ASSERT_GT(stand, 500u);
  EXPECT_EQ(stand_kept, 0u);
}

TEST(BaseFit, RefusesANegativeCut) {
  PointCloud c;
  BaseParams p;
  p.below_mm = -1;
  EXPECT_THROW(fit_base(c, p), Error);
}

/// The plan at the rim against the truth.
struct RimTruth {
  double standoff_max = 0, axis_max_deg = 0;  ///< laser-on targets against the true surface
  double lowest_focus_mm = 1e9;               ///< the lowest laser-on focal point above the true base
  double band_true = 0;                       ///< the bottom 5 % height band's coverage, true surface
  std::size_t laser_on = 0;
};

RimTruth rim_truth(const SynthParams& sp, const SynthResult& scan, const JobResult& r) {
  RimTruth t;
  const Eigen::Isometry3d shape_to_part = r.frame.scan_to_part * scan.truth.pose;
  const Eigen::Isometry3d part_to_shape = shape_to_part.inverse();
  for (const Target& g : r.plan.path.targets) {
    if (g.kind != TargetKind::clean || !g.laser) continue;
    ++t.laser_on;
    const Eigen::Vector3d f = part_to_shape * g.focus;
    const Eigen::Vector3d c = sp.shape.closest_point(f);
    t.standoff_max = std::max(t.standoff_max, (f - c).norm());
    t.lowest_focus_mm = std::min(t.lowest_focus_mm, f.z());
    // The tool axis (the beam) against the true inward normal there.
    const Eigen::Vector3d beam = part_to_shape.linear() * g.tool_axis();
    const double cosang = std::clamp(-beam.normalized().dot(sp.shape.normal_at(c)), -1.0, 1.0);
    t.axis_max_deg = std::max(t.axis_max_deg, std::acos(cosang) * 180 / 3.14159265358979323846);
  }
  // Coverage of the bottom 5 % of the true height on the true surface, and as the plan reports it.
  const test::TrueSamples ts = test::true_samples(sp.shape, shape_to_part, 2.5);
  const test::TrueCoverage tc = test::true_coverage(ts, r, coverage_params(JobConfig{}), sp.shape.length_mm);
  double a = 0, c = 0;
  for (std::size_t i = 0; i < ts.area.size(); ++i) {
    if (ts.z[i] > 0.05 * sp.shape.length_mm) continue;
    a += ts.area[i];
    c += tc.count[i] ? ts.area[i] : 0.0;
  }
  t.band_true = a > 0 ? c / a : 0;
  return t;
}

void expect_rim_planned(const SynthParams& sp, const SynthResult& scan, const JobResult& r, const char* what) {
  const RimTruth t = rim_truth(sp, scan, r);
  const JobConfig job;
  const CoverageParams cp = coverage_params(job);
  ASSERT_GT(t.laser_on, 1000u) << what;
  // Every laser-on focal point on the true surface within the depth of focus (it was 25 mm at the
  // rim of a 100 k point demo scan whose model the outliers under the rim bent).
  EXPECT_LT(t.standoff_max, cp.focal_depth_mm) << what;
  // None more than 1 mm below the true base: the beam does not reach past the rim into the stand.
  EXPECT_GT(t.lowest_focus_mm, -1.0) << what;
  // Perpendicular to the true surface within the incidence limit (23.5 deg off at that rim).
  EXPECT_LT(t.axis_max_deg, cp.max_incidence_rad * 180 / 3.14159265358979323846) << what;
  // The bottom band is cleaned on the true surface, and as the plan says.
  EXPECT_GE(t.band_true, 0.995) << what;
  // No sliver rings: every ring below the apex cap covers at least half the line in focus.
  const auto& layers = r.slices.layers;
  for (std::size_t l = 0; l + 1 < layers.size(); ++l)
    EXPECT_GE(layers[l].band_mm, 0.5 * job.segment.h_mm) << what << " layer " << l << " at z " << layers[l].ring_z;
}

TEST(BaseRim, OutliersUnderTheRimNoLongerBendThePlan) {
  const SynthParams sp = ogive(0.01, 0, "random");
  const SynthResult scan = synth_radome(sp);
  const JobResult r = run_pipeline(scan.cloud, JobConfig{}, "ogive");
  EXPECT_TRUE(r.base.found);
  expect_rim_planned(sp, scan, r, "outliers");
}

TEST(BaseRim, AScanOnAFixturePlansLikeTheScanWithout) {
  const SynthParams bare = ogive(0.01, 0, "random"), fixed = ogive(0.01, 60, "random");
  const SynthResult a = synth_radome(bare), b = synth_radome(fixed);
  const JobResult ra = run_pipeline(a.cloud, JobConfig{}, "bare");
  const JobResult rb = run_pipeline(b.cloud, JobConfig{}, "fixture");
  expect_rim_planned(fixed, b, rb, "fixture");
  // The fixture is gone: the same rings (within one), the same area to within 1 %.
  EXPECT_NEAR(static_cast<double>(rb.slices.layers.size()), static_cast<double>(ra.slices.layers.size()), 1.0);
  EXPECT_NEAR(rb.coverage.measured_area_m2, ra.coverage.measured_area_m2, 0.01 * ra.coverage.measured_area_m2);
  // Removed and counted: nothing the plan kept lies below the true base or out on the ring (the
  // voxel grid thins the fixture, so its points are counted against the truth, not the input).
  const Eigen::Isometry3d part_to_shape = (rb.frame.scan_to_part * b.truth.pose).inverse();
  std::size_t fixture_left = 0;
  for (const Eigen::Vector3f& p : rb.part.positions) {
    const Eigen::Vector3d q = part_to_shape * p.cast<double>();
    fixture_left += q.z() < -1.0 || (q.z() < 5.0 && std::hypot(q.x(), q.y()) > 455.0);
  }
  EXPECT_EQ(fixture_left, 0u);
  EXPECT_GT(rb.outer_skin.removed_below + rb.base.removed, 30000u);
  // And reported in the notes.
  bool noted = false;
  for (const std::string& n : rb.plan.notes) noted = noted || n.find("base: ") == 0 || n.find("outer skin: ") == 0;
  EXPECT_TRUE(noted);
}

}  // namespace
}  // namespace cleanpath

namespace cleanpath {
namespace {

/// A full ogive scan in its shape frame, cut at height `cut_mm`: what lies above (shifted so the cut
/// is z = 0) and what lies below it (the same shift), as a base step that cut the part would leave.
struct Cut {
  PointCloud part;
  std::vector<Eigen::Vector3f> below;
};
Cut cut_at(const SynthResult& s, double cut_mm) {
  Cut c;
  const Eigen::Vector3f dz(0, 0, static_cast<float>(cut_mm));
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    if (s.label[i] == 1) continue;  // no outliers: the share is of the surface
    if (s.cloud.positions[i].z() >= cut_mm) c.part.positions.push_back(s.cloud.positions[i] - dz);
    else c.below.push_back(s.cloud.positions[i] - dz);
  }
  return c;
}

// Never a PASS for part of the part: a cut 500 mm up a 1200 mm ogive removed the skin's own
// continuation, which the walk over everything finds again; its share is the true area share (the
// simulator samples by area) and over the limit the plan is refused. A fixture under the rim is not
// the part.
TEST(RemovalCheck, ACutThroughThePartIsFoundAndItsShareMeasured) {
  SynthParams sp = ogive(0, 0, "identity");
  sp.views = 0;
  sp.holes = 0;
  const SynthResult s = synth_radome(sp);
  const Cut c = cut_at(s, 500);
  const RemovalCheck m = check_removals(c.part, c.below, OuterSkinResult{}, 0.2);
  const double truth = static_cast<double>(c.below.size()) / static_cast<double>(c.below.size() + c.part.size());
  ASSERT_GT(truth, 0.5);
  EXPECT_NEAR(m.part_removed_fraction, truth, 0.02);
  EXPECT_NEAR(m.skin_continues_to_mm, -500.0, 10.0);
  EXPECT_TRUE(m.refused);
  EXPECT_NE(m.describe(1.0, 0.2).find("refused"), std::string::npos);
  // Accepted when the limit allows it.
  EXPECT_FALSE(check_removals(c.part, c.below, OuterSkinResult{}, 1.0).refused);
}

TEST(RemovalCheck, AFixtureUnderTheRimIsNotThePart) {
  const SynthResult s = synth_radome(ogive(0, 60, "identity"));
  const Cut c = cut_at(s, 0);  // the rim: the fixture is below it (and its top face at it)
  PointCloud part;
  std::vector<Eigen::Vector3f> removed = c.below;
  for (std::size_t i = 0, k = 0; i < s.cloud.size(); ++i) {
    if (s.label[i] == 1 || s.cloud.positions[i].z() < 0) continue;
    (s.label[i] == 2 ? removed.push_back(c.part.positions[k]) : part.positions.push_back(c.part.positions[k]));
    ++k;
  }
  ASSERT_GT(removed.size(), 10000u);
  const RemovalCheck m = check_removals(part, removed, OuterSkinResult{}, 0.2);
  EXPECT_EQ(m.part_removed_points, 0u);
  EXPECT_FALSE(m.refused);
}

}  // namespace
}  // namespace cleanpath
