// The touch-up pass (plan/touch_up.hpp) against the ground truth: a plan with a deliberate gap (the
// laser switched off over 30 deg of one ring) is touched up from the verifier's uncovered patches,
// and the simulator's TRUE surface must be covered again, by in-focus, perpendicular arcs that fire
// only over the gap, each within its angular region.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/plan/touch_up.hpp"
#include "cleanpath/verify/coverage.hpp"
#include "support/true_surface.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = std::numbers::pi;

struct Fixture {
  SynthParams sp;
  SynthResult scan;
  JobConfig job;
  JobResult r;
  Eigen::Isometry3d shape_to_part;
  test::TrueSamples truth;
};

const Fixture& fixture() {
  static const Fixture* f = [] {
    auto* x = new Fixture;
    x->sp.shape.kind = RadomeShapeKind::tangent_ogive;
    x->sp.shape.length_mm = 1200;
    x->sp.shape.diameter_mm = 900;
    x->sp.points = 100000;
    x->sp.noise_mm = 0.3;
    x->sp.pose = "random";
    x->sp.seed = 5;
    x->scan = synth_radome(x->sp);
    x->job.plan.touch_up = false;
    x->r = run_pipeline(x->scan.cloud, x->job, "ogive");
    x->shape_to_part = x->r.frame.scan_to_part * x->scan.truth.pose;
    x->truth = test::true_samples(x->sp.shape, x->shape_to_part, 2.5);
    return x;
  }();
  return *f;
}

double azimuth(const Eigen::Vector3d& p) {
  double a = std::atan2(p.y(), p.x());
  return a < 0 ? a + 2 * kPi : a;
}

/// Laser off on the clean targets of `layer` whose focal point lies in azimuth [a0, a1) (rad).
std::size_t cut_gap(Plan& plan, int layer, double a0, double a1) {
  std::size_t n = 0;
  for (Target& t : plan.path.targets) {
    if (t.kind != TargetKind::clean || t.layer != layer || !t.laser) continue;
    const double a = azimuth(t.focus);
    if (a >= a0 && a < a1) t.laser = false, ++n;
  }
  return n;
}

std::vector<TouchUpSpot> spots_of(const std::vector<UncoveredPatch>& patches, double min_mm2) {
  std::vector<TouchUpSpot> s;
  for (const UncoveredPatch& u : patches)
    if (u.area_mm2 >= min_mm2)
      s.push_back({u.azimuth_begin_deg * kPi / 180, u.azimuth_end_deg * kPi / 180, u.z_min_mm, u.z_max_mm, u.area_mm2});
  return s;
}

/// Every laser-on touch-up target: focal point within the depth of focus of the TRUE surface, tool
/// axis within 1.5 deg of its inward normal (the model's normal error is 0.1-0.3 deg), and inside
/// one of the spots' azimuth ranges plus the 10 mm margin (and 1 deg for the patch's bins).
void expect_good_touch_up(const Fixture& f, const Plan& plan, const std::vector<TouchUpSpot>& spots,
                          const CoverageParams& cp) {
  const Eigen::Isometry3d part_to_shape = f.shape_to_part.inverse();
  std::size_t on = 0;
  for (const Target& t : plan.path.targets) {
    if (!t.touch_up || t.kind != TargetKind::clean || !t.laser) continue;
    ++on;
    const Eigen::Vector3d p = part_to_shape * t.focus;
    EXPECT_LE(f.sp.shape.distance_to_surface(p), cp.focal_depth_mm);
    const Eigen::Vector3d n = part_to_shape.linear() * (-t.tool_axis());
    const double angle = std::acos(std::clamp(n.dot(f.sp.shape.normal_at(f.sp.shape.closest_point(p))), -1.0, 1.0));
    EXPECT_LE(angle * 180 / kPi, 1.5);
    const double a = azimuth(t.focus), rho = std::hypot(t.focus.x(), t.focus.y());
    bool inside = false;
    for (const TouchUpSpot& s : spots) {
      const double m = 10 / std::max(rho, 10.0) + kPi / 180 + 1e-6;
      for (double w : {-2 * kPi, 0.0, 2 * kPi})
        inside = inside || (a + w >= s.azimuth_begin - m && a + w <= s.azimuth_end + m);
    }
    EXPECT_TRUE(inside) << "a touch-up arc fires at azimuth " << a * 180 / kPi << " deg, outside every patch";
  }
  EXPECT_GT(on, 0u);
}

TEST(TouchUp, RestoresTheTrueCoverageOfAGapWithArcsOnlyOverIt) {
  const Fixture& f = fixture();
  const CoverageParams cp = coverage_params(f.job);
  const double before = test::true_coverage(f.truth, f.r, cp, f.sp.shape.length_mm).coverage;
  ASSERT_GE(before, 0.99);

  JobResult& r = const_cast<JobResult&>(f.r);  // the path is restored below
  const Path original = r.plan.path;
  ASSERT_GT(cut_gap(r.plan, 4, 40 * kPi / 180, 70 * kPi / 180), 5u);
  const CoverageResult gap = simulate_coverage(r.part, *r.model, r.plan.path, cp);
  update_metrics(r.plan);
  const double length_with_gap = r.plan.metrics.clean_length_mm, cycle_with_gap = r.plan.metrics.cycle_time_s;
  const double with_gap = test::true_coverage(f.truth, r, cp, f.sp.shape.length_mm).coverage;
  EXPECT_LT(with_gap, before - 0.005);  // the gap is real: ~1 % of the part

  const std::vector<TouchUpSpot> spots = spots_of(uncovered_patches(gap), f.job.plan.touch_up_min_mm2);
  ASSERT_FALSE(spots.empty());
  PlanParams pp = effective_plan_params(f.job);
  pp.model = r.model.get();
  const Profile meridian = model_profile(*r.model);
  const TouchUpResult tu = add_touch_up(r.plan, spots, pp, meridian, segment_params(f.job));
  EXPECT_GE(tu.arcs, 1u);
  EXPECT_EQ(tu.spots, spots.size());
  const double after = test::true_coverage(f.truth, r, cp, f.sp.shape.length_mm).coverage;
  expect_good_touch_up(f, r.plan, spots, cp);
  // Short arcs, not rings: the laser-on length added stays near the gap's (30 deg of a ~440 mm
  // radius ring, 230 mm) plus the small patches elsewhere, far below one ring (2.8 m).
  EXPECT_LT(tu.clean_length_mm, 1200.0);
  // Restored: within 0.1 % of the plan without the gap, and the verifier agrees.
  EXPECT_GE(after, before - 0.001);
  const CoverageResult again = simulate_coverage(r.part, *r.model, r.plan.path, cp);
  EXPECT_NEAR(again.coverage_fraction, after, 0.005);
  EXPECT_GE(again.coverage_fraction, 0.995);
  // The metrics count the touch-up: its laser-on length, and a longer cycle.
  EXPECT_NEAR(r.plan.metrics.clean_length_mm, length_with_gap + tu.clean_length_mm, 1e-6 * length_with_gap);
  EXPECT_GT(r.plan.metrics.cycle_time_s, cycle_with_gap);
  r.plan.path = original;
  update_metrics(r.plan);
}

// Touch-up rounds against the ground truth: a one-sided scan of a squat ellipsoid dome (L/D 0.33)
// whose scanned border is slanted, so that one round's arcs (each over a whole patch's azimuth and
// height range) leave corners of the patches at the arcs' ends. One round ends under the coverage
// gate; the rounds that follow each raise the coverage (on the TRUE surface too) until the gate
// passes, and every target still passes the gate.
TEST(TouchUp, RoundsCleanWhatTheFirstRoundLeftOnAOneSidedSquatDome) {
  SynthParams sp;
  sp.shape.kind = RadomeShapeKind::ellipsoid;
  sp.shape.length_mm = 300;
  sp.shape.diameter_mm = 900;
  sp.points = 400000;
  sp.views = 1;
  sp.noise_mm = 0.3;
  sp.pose = "random";
  sp.seed = 3;
  const SynthResult scan = synth_radome(sp);
  // A gate of 99.7 %: since the rim is found from the skin (issue 26), one round ends at 99.53 %
  // (it was 99.35 %), three at 99.79 %; the default 99.5 % no longer tells them apart.
  JobConfig one;
  one.safety.min_coverage = 0.997;
  one.plan.touch_up_rounds = 1;
  const JobResult r1 = run_pipeline(scan.cloud, one, "squat");
  JobConfig job = one;  // the default: up to 3 rounds
  job.plan.touch_up_rounds = JobConfig{}.plan.touch_up_rounds;
  ASSERT_GE(job.plan.touch_up_rounds, 2);
  const JobResult r = run_pipeline(scan.cloud, job, "squat");
  ASSERT_EQ(r1.touch_up_coverage.size(), 1u);
  ASSERT_GE(r.touch_up_coverage.size(), 2u);
  // Each kept round raised the coverage, and the first one is the one-round plan's.
  EXPECT_DOUBLE_EQ(r.touch_up_coverage.front(), r1.coverage.coverage_fraction);
  for (std::size_t k = 1; k < r.touch_up_coverage.size(); ++k)
    EXPECT_GT(r.touch_up_coverage[k], r.touch_up_coverage[k - 1]);
  EXPECT_DOUBLE_EQ(r.touch_up_coverage.back(), r.coverage.coverage_fraction);
  EXPECT_LT(r1.coverage.coverage_fraction, job.safety.min_coverage);  // one round: refused
  EXPECT_GE(r.coverage.coverage_fraction, job.safety.min_coverage);   // the rounds: passed
  EXPECT_TRUE(r.safety.ok()) << r.safety.summary();
  // The same on the simulator's true surface (what the scan measured of it).
  const CoverageParams cp = coverage_params(job);
  const auto truth_of = [&](const JobResult& x) {
    const test::TrueSamples ts = test::true_samples(sp.shape, x.frame.scan_to_part * scan.truth.pose, 2.5);
    return test::true_coverage(ts, x, cp, sp.shape.length_mm).coverage;
  };
  const double t1 = truth_of(r1), t = truth_of(r);
  EXPECT_GT(t, t1 + 0.001);
  EXPECT_GE(t, job.safety.min_coverage - 0.005);  // the reported figure's tolerance (verify.TrueCoverage)
  EXPECT_NEAR(r.coverage.coverage_fraction, t, 0.005);
}

TEST(TouchUp, ArcsAreCutAtRegionBordersAndStayInTheirRegion) {
  const Fixture& f = fixture();
  const CoverageParams cp = coverage_params(f.job);
  PlanParams pp = effective_plan_params(f.job);
  pp.model = f.r.model.get();
  // Three regions of 120 deg from 0; a gap over the border at 120 deg.
  const std::vector<AzimuthRange> ranges = {{0, 2 * kPi / 3}, {2 * kPi / 3, 4 * kPi / 3}, {4 * kPi / 3, 2 * kPi}};
  Plan plan = plan_path(f.r.part, *f.r.index, f.r.slices, pp, ranges);
  ASSERT_GT(cut_gap(plan, 5, 105 * kPi / 180, 135 * kPi / 180), 5u);
  const CoverageResult gap = simulate_coverage(f.r.part, *f.r.model, plan.path, cp);
  const std::vector<TouchUpSpot> spots = spots_of(uncovered_patches(gap), pp.touch_up_min_mm2);
  ASSERT_FALSE(spots.empty());
  const Profile meridian = model_profile(*f.r.model);
  const std::size_t n_before = plan.path.targets.size();
  const TouchUpResult tu = add_touch_up(plan, spots, pp, meridian, segment_params(f.job), ranges);
  EXPECT_GE(tu.arcs, 2u);  // the gap's two pieces, one per region
  EXPECT_GT(plan.path.targets.size(), n_before);
  // Every region's targets are contiguous, the touch-up ones inside their region's azimuth range,
  // and each region's path still ends with its retract.
  const auto& ts = plan.path.targets;
  for (std::size_t i = 1; i < ts.size(); ++i) EXPECT_LE(ts[i - 1].region, ts[i].region) << i;
  int pieces_in_1 = 0, pieces_in_2 = 0;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const Target& t = ts[i];
    if (i + 1 == ts.size() || ts[i + 1].region != t.region) {
      EXPECT_EQ(t.kind, TargetKind::retract) << "region " << t.region;
    }
    if (!t.touch_up || t.kind != TargetKind::clean) continue;
    const AzimuthRange& R = ranges[static_cast<std::size_t>(t.region)];
    const double a = azimuth(t.focus);
    EXPECT_GE(a, R.begin - 1e-6) << "region " << t.region;
    EXPECT_LE(a, R.end + 1e-6) << "region " << t.region;
    if (t.laser && std::fabs(a - 2 * kPi / 3) < 20 * kPi / 180) (t.region == 0 ? pieces_in_1 : pieces_in_2) += 1;
  }
  EXPECT_GT(pieces_in_1, 0) << "the gap's part in region 1 is not touched up";
  EXPECT_GT(pieces_in_2, 0) << "the gap's part in region 2 is not touched up";
  const CoverageResult again = simulate_coverage(f.r.part, *f.r.model, plan.path, cp);
  EXPECT_GE(again.coverage_fraction, 0.995);
}

}  // namespace
}  // namespace cleanpath

namespace cleanpath {
namespace {

// Bounded work (issue 26): where the focus reach is tiny (here a 0.3 mm depth of focus) the rings'
// pitch falls to 5 mm, and a spot 300 mm tall would ask 60 rings where its height needs 4 at the
// line: more than 4 x that, it is not touched up, and says so. A long thin band all round (a rim
// strip, 1 mm tall) needs one ring however long it is, and is touched up (an earlier bound on
// length over area skipped the real wok's rim strips).
TEST(TouchUp, ASpotThatWouldAskManyMoreRingsThanItsHeightNeedsIsNotTouchedUp) {
  const Fixture& f = fixture();
  PlanParams pp = effective_plan_params(f.job);
  pp.model = f.r.model.get();
  const Profile meridian = model_profile(*f.r.model);
  SegmentParams sp = segment_params(f.job);
  sp.focal_depth_mm = 0.3;
  const TouchUpSpot tall{0.2, 0.3, 300.0, 600.0, 9000.0};   // 0.1 rad x 300 mm
  const TouchUpSpot strip{0.0, 2 * kPi, 300.0, 301.0, 100.0};  // all round, 1 mm tall
  Plan plan = f.r.plan;
  const TouchUpResult tu = add_touch_up(plan, {tall, strip}, pp, meridian, sp, {});
  EXPECT_EQ(tu.skipped_spots, 1u);
  EXPECT_DOUBLE_EQ(tu.skipped_area_mm2, 9000.0);
  EXPECT_EQ(tu.spots, 1u);  // the strip
  EXPECT_GT(tu.clean_length_mm, 2500.0);  // a whole turn of the 450 mm radius ring at 300 mm
}

}  // namespace
}  // namespace cleanpath
