// The trajectory (paper 2.3) against ground truth: a simulated radome (noise 0.3 mm, 1 % outliers,
// holes, random pose, four scanner stations) through the whole pipeline; every cleaning target must
// sit at the focal distance from the TRUE surface along the TRUE normal.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/parallel.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/job/plan_json.hpp"
#include "cleanpath/plan/process.hpp"
#include "../support/test_support.hpp"

namespace cleanpath {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

struct Scenario {
  SynthParams synth;
  SynthResult scan;
  JobConfig job;
  JobResult result;
};

SynthParams sample_radome(std::uint64_t seed) {
  SynthParams p;
  p.shape.kind = RadomeShapeKind::tangent_ogive;
  p.shape.length_mm = 1200;
  p.shape.diameter_mm = 900;
  p.points = 250000;
  p.views = 4;
  p.noise_mm = 0.3;
  p.outliers = 0.01;
  p.holes = 2;
  p.pose = "random";
  p.seed = seed;
  return p;
}

const Scenario& ogive() {
  static const Scenario s = [] {
    Scenario x;
    x.synth = sample_radome(7);
    x.scan = synth_radome(x.synth);
    x.result = run_pipeline(x.scan.cloud, x.job, "synth");
    return x;
  }();
  return s;
}

/// Part frame -> the simulator's shape frame.
Eigen::Isometry3d part_to_shape(const Scenario& s) {
  return s.scan.truth.pose.inverse() * s.result.frame.scan_to_part.inverse();
}

TEST(Process, TableOneRates) {
  ProcessParams p;  // Table 1: 0.34 mm, 50 kHz, 50 % overlaps, line h = 100 mm
  const ProcessRates r = process_rates(p);
  EXPECT_NEAR(r.spot_pitch_mm, 0.17, 1e-12);
  EXPECT_NEAR(r.line_pitch_mm, 0.17, 1e-12);
  EXPECT_NEAR(r.area_rate_mm2_s, 50000 * 0.17 * 0.17, 1e-9);        // 1445 mm²/s
  EXPECT_NEAR(r.line_rate_hz, 50000 / (100 / 0.17), 1e-9);            // 85 lines/s
  EXPECT_NEAR(r.tcp_speed_mm_s, r.line_rate_hz * 0.17, 1e-12);        // 14.45 mm/s
  EXPECT_NEAR(r.tcp_speed_mm_s * p.line_mm, r.area_rate_mm2_s, 1e-9);  // swept area = area rate
  // The defaults fit together (20 mJ x 50 kHz = the 1 kW source): nothing capped, no note.
  EXPECT_NEAR(r.pulse_mj, 20, 1e-12);
  EXPECT_TRUE(r.notes.empty());
  {
    // Table 1's 50 mJ at 50 kHz would be 2.5 kW from a 1 kW source: capped at 20 mJ, with a note.
    ProcessParams q = p;
    q.laser.pulse_mj = 50;
    const ProcessRates c = process_rates(q);
    EXPECT_NEAR(c.pulse_mj, 20, 1e-12);
    ASSERT_EQ(c.notes.size(), 1u);
    // 50 mJ at 20 kHz is the source's full 1 kW: not capped.
    q.laser.rep_rate_khz = 20;
    EXPECT_NEAR(process_rates(q).pulse_mj, 50, 1e-12);
    EXPECT_TRUE(process_rates(q).notes.empty());
  }
  p.mode = CleaningMode::step;
  EXPECT_NEAR(process_rates(p).dwell_s, 100 * 100 / r.area_rate_mm2_s, 1e-9);
  p.laser.spot_overlap = 1.0;
  EXPECT_THROW(process_rates(p), Error);
}

TEST(PlanTruth, CleaningTargetsAtFocalDistanceAlongTheTrueNormal) {
  const Scenario& s = ogive();
  const Eigen::Isometry3d to_shape = part_to_shape(s);
  const double L = s.job.plan.focal_mm;
  std::size_t n = 0;
  double worst_d = 0, worst_axis = 0, worst_dir = 0;
  for (const Target& t : s.result.plan.path.targets) {
    if (t.kind != TargetKind::clean) continue;
    const Eigen::Vector3d q = to_shape * t.position;
    const Eigen::Vector3d c = s.scan.truth.shape.closest_point(q);
    const Eigen::Vector3d normal = s.scan.truth.shape.normal_at(c);
    const double d = (q - c).norm();
    worst_d = std::max(worst_d, std::fabs(d - L));
    worst_dir = std::max(worst_dir, angle_deg(q - c, normal));
    worst_axis = std::max(worst_axis, angle_deg(to_shape.linear() * t.tool_axis(), -normal));
    // The TCP is the focal point: L along the tool axis from the tool point.
    EXPECT_NEAR((t.focus - t.position).norm(), L, 1e-9);
    ++n;
  }
  EXPECT_GT(n, 500u);
  EXPECT_LE(worst_d, 0.5) << "standoff error (mm) over " << n << " cleaning targets";
  EXPECT_LE(worst_dir, 2.0) << "offset direction vs true normal (deg)";
  EXPECT_LE(worst_axis, 2.0) << "tool axis vs true normal (deg)";
}

TEST(PlanTruth, ProjectionMovesCentroidsOntoTheSurface) {
  const Scenario& s = ogive();
  const Eigen::Isometry3d to_shape = part_to_shape(s);
  // The centroid of a curved patch is inside the shell: the projection moves it outward, by about
  // 2/3 of the sagitta (100 mm patch on radius R: 100^2 / (8 R) * 2/3 ~ 1.85 mm at R = 450).
  double max_in = 0;
  for (const CleaningPoint& cp : s.result.plan.points) {
    const double before = s.scan.truth.shape.distance_to_surface(to_shape * cp.centroid);
    const double after = s.scan.truth.shape.distance_to_surface(to_shape * cp.point);
    max_in = std::max(max_in, before);
    EXPECT_LE(after, 0.3) << "slice " << cp.slice << " still " << after << " mm off the true surface, layer " << cp.layer;
  }
  EXPECT_GT(max_in, 0.8) << "centroids should be visibly inside the shell";
  EXPECT_GT(s.result.plan.metrics.mean_correction_mm, 0.3);
}

TEST(PlanPath, EverySliceCleanedOnceAndCurvesPassThroughTheToolPoints) {
  const Scenario& s = ogive();
  const Plan& plan = s.result.plan;
  std::map<int, int> seen;
  std::map<int, const Target*> at;
  for (const Target& t : plan.path.targets)
    if (t.slice >= 0) ++seen[t.slice], at[t.slice] = &t;
  EXPECT_EQ(seen.size(), s.result.slices.slices.size()) << "every slice has its cleaning target";
  for (const auto& [slice, count] : seen) EXPECT_EQ(count, 1) << "slice " << slice;
  const double L = s.job.plan.focal_mm;
  for (const CleaningPoint& cp : plan.points) {
    if (cp.slice < 0) continue;  // a point the planner added on a small ring (plan.cpp): not a slice's
    ASSERT_TRUE(at.count(cp.slice));
    // eq. 18: Q = u + L n, exactly a target.
    EXPECT_LE((at[cp.slice]->position - (cp.point + L * cp.normal)).norm(), 1e-6);
    EXPECT_LE(angle_deg(at[cp.slice]->tool_axis(), -cp.normal), 1e-5);  // acos resolution near 0
  }
}

TEST(PlanPath, SmoothPosesNoRollFlipsAndBoundedSteps) {
  const Scenario& s = ogive();
  const auto& ts = s.result.plan.path.targets;
  const PlanParams& p = s.job.plan;
  ASSERT_GT(ts.size(), 10u);
  EXPECT_EQ(ts.front().kind, TargetKind::approach);
  EXPECT_EQ(ts.back().kind, TargetKind::retract);
  for (std::size_t i = 1; i < ts.size(); ++i) {
    const double step = (ts[i].position - ts[i - 1].position).norm();
    if (ts[i].kind != TargetKind::approach && ts[i].kind != TargetKind::retract && ts[i - 1].kind != TargetKind::approach) {
      EXPECT_LE(step, p.max_step_mm + 1e-6) << "target " << i;
    }
    // Orientation changes between neighbours stay small: no 180 deg roll about the tool axis.
    const double dang = ts[i].orientation.angularDistance(ts[i - 1].orientation) / kDeg;
    EXPECT_LE(dang, 15.0) << "target " << i << " " << target_kind_name(ts[i].kind);
    EXPECT_NEAR(ts[i].orientation.norm(), 1.0, 1e-12);
  }
}

TEST(PlanPath, LayersAreC2InsideAndC1AtTransitions) {
  const Scenario& s = ogive();
  const Plan& plan = s.result.plan;
  int transitions = 0;
  for (std::size_t k = 0; k < plan.layers.size(); ++k) {
    const LayerPlan& lp = plan.layers[k];
    if (lp.stepped) continue;
    const BSpline& c = lp.curve;
    // C2 inside: second derivative continuous across every interior knot (left/right limits).
    for (std::size_t i = static_cast<std::size_t>(c.degree) + 1; i + c.degree + 1 < c.knots.size(); ++i) {
      const double u = c.knots[i];
      if (u <= c.u_begin() || u >= c.u_end()) continue;
      const double h = 1e-7 * (c.u_end() - c.u_begin());
      const Eigen::Vector3d d2l = c.derivative(u - h, 2), d2r = c.derivative(u + h, 2);
      EXPECT_LE((d2l - d2r).norm(), 1e-3 * std::max(1.0, d2l.norm())) << "layer " << lp.layer << " knot " << i;
    }
    // C1 at the transitions (eq. 22): tangent direction jump < 0.5 deg at both joints.
    if (k > 0 && !lp.entry.control.empty() && !plan.layers[k - 1].stepped) {
      const BSpline& prev = plan.layers[k - 1].curve;
      const BSpline& tr = lp.entry;
      EXPECT_LE(angle_deg(prev.derivative(prev.u_end()), tr.derivative(tr.u_begin())), 0.5) << "into transition " << k;
      EXPECT_LE(angle_deg(tr.derivative(tr.u_end()), c.derivative(c.u_begin())), 0.5) << "out of transition " << k;
      ++transitions;
    }
  }
  EXPECT_GE(transitions, 5);
}

TEST(PlanPath, SerpentineAlternatesClosedRings) {
  const Scenario& s = ogive();
  int closed = 0;
  for (std::size_t k = 0; k < s.result.plan.layers.size(); ++k) {
    const LayerPlan& lp = s.result.plan.layers[k];
    EXPECT_EQ(lp.reversed, k % 2 == 1);
    if (!lp.stepped) {
      EXPECT_TRUE(lp.closed);
      ++closed;
      // A closed ring returns to its start.
      const auto& ts = s.result.plan.path.targets;
      EXPECT_LE((ts[lp.first_target].position - ts[lp.end_target - 1].position).norm(), 1e-6);
    }
  }
  EXPECT_GE(closed, 5);
}

TEST(PlanMetrics, CycleTimeAndEfficiencyAddUp) {
  const Scenario& s = ogive();
  const Plan& plan = s.result.plan;
  const auto& ts = plan.path.targets;
  double t = 0, on = 0, area = 0;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    if (i > 0) {
      const double dt = (ts[i].focus - ts[i - 1].focus).norm() / ts[i].speed_mm_s;
      t += dt;
      if (ts[i].laser) on += dt;
    }
    t += ts[i].dwell_s;
  }
  for (const Slice& sl : s.result.slices.slices) area += sl.area_mm2;
  const PlanMetrics& m = plan.metrics;
  EXPECT_NEAR(m.cycle_time_s, t, 1e-6 * t);
  EXPECT_NEAR(m.clean_time_s, on, 1e-6 * on);
  EXPECT_NEAR(m.surface_area_m2, area * 1e-6, 1e-9);
  // The radome's lateral area (the scan misses the apex cap and the holes): within 10 %.
  EXPECT_NEAR(m.surface_area_m2, s.scan.truth.shape.area_mm2() * 1e-6, 0.1 * s.scan.truth.shape.area_mm2() * 1e-6);
  // Honest efficiency: the area the footprint really covers, over the cell's cycle (one region here:
  // no part turns) and over the laser-on time.
  EXPECT_NEAR(m.covered_area_m2, s.result.coverage.covered_area_m2, 1e-12);
  // At most the part's area, within the model's area accuracy (1 %, test_true_coverage).
  EXPECT_LT(m.covered_area_m2, 1.01 * s.scan.truth.shape.area_mm2() * 1e-6);
  EXPECT_NEAR(m.cell_cycle_time_s, m.cycle_time_s, 1e-9);
  EXPECT_NEAR(m.efficiency_m2_per_h, m.covered_area_m2 / t * 3600, 1e-9 * m.efficiency_m2_per_h);
  EXPECT_NEAR(m.laser_on_rate_m2_per_h, m.covered_area_m2 / on * 3600, 1e-9 * m.laser_on_rate_m2_per_h);
  EXPECT_GT(m.utilisation, 0.5);
  EXPECT_LT(m.utilisation, 1.0);
  // Continuous mode cannot beat the ideal area rate.
  EXPECT_LT(m.efficiency_m2_per_h, m.ideal_area_rate_m2_per_h);
}

TEST(PlanModes, StepModeDwellsAtEveryCleaningPoint) {
  const Scenario& s = ogive();
  JobConfig job;
  job.plan.process.mode = CleaningMode::step;
  const Plan plan = plan_from_points(s.result.plan.points, s.result.part, *s.result.index, s.result.slices, effective_plan_params(job));
  const double dwell = 100.0 * 100.0 / plan.rates.area_rate_mm2_s;
  std::size_t dwells = 0;
  for (const Target& t : plan.path.targets) {
    EXPECT_FALSE(t.laser) << "step mode moves with the laser off";
    if (t.slice >= 0) {
      EXPECT_TRUE(t.fine);
      EXPECT_NEAR(t.dwell_s, dwell, 1e-9);
      ++dwells;
    }
  }
  std::size_t slice_points = 0;  // (points the continuous plan added on small rings have no slice)
  for (const CleaningPoint& cp : plan.points) slice_points += cp.slice >= 0;
  EXPECT_EQ(dwells, slice_points);
}

TEST(PlanModes, RegionsAreOpenArcsBorderToBorder) {
  const Scenario& s = ogive();
  JobConfig job;
  const std::vector<AzimuthRange> regions = {{0, std::numbers::pi}, {std::numbers::pi, 2 * std::numbers::pi}};
  const Plan plan = plan_from_points(s.result.plan.points, s.result.part, *s.result.index, s.result.slices, effective_plan_params(job), regions);
  int region_starts = 0;
  for (std::size_t i = 0; i < plan.path.targets.size(); ++i) {
    const Target& t = plan.path.targets[i];
    if (t.kind == TargetKind::approach) ++region_starts;
  }
  EXPECT_EQ(region_starts, 2);
  for (const LayerPlan& lp : plan.layers) {
    EXPECT_FALSE(lp.closed);
    if (lp.stepped) continue;
    // The arc runs from one region border to the other (azimuth of the focal points).
    const auto& ts = plan.path.targets;
    auto az = [](const Eigen::Vector3d& p) { return std::atan2(p.y(), p.x()); };
    const double a0 = az(ts[lp.first_target].focus), a1 = az(ts[lp.end_target - 1].focus);
    const double b0 = regions[static_cast<std::size_t>(lp.region)].begin, b1 = regions[static_cast<std::size_t>(lp.region)].end;
    auto on_border = [&](double a, double r) {
      auto dist = [](double x, double y) {
        double d = std::fmod(std::fabs(x - y), 2 * std::numbers::pi);
        return std::min(d, 2 * std::numbers::pi - d);
      };
      // On the border (1e-3 rad: the station is moved onto the measured surface), or at most half a
      // station spacing past it when the end cleaning point lies closer than that to the border.
      return std::min(dist(a, b0), dist(a, b1)) < 1e-3 + 0.5 * job.plan.station_spacing_mm / r;
    };
    auto rad = [](const Eigen::Vector3d& p) { return std::hypot(p.x(), p.y()); };
    EXPECT_TRUE(on_border(a0, rad(ts[lp.first_target].focus))) << "layer " << lp.layer << " starts at " << a0 / kDeg;
    EXPECT_TRUE(on_border(a1, rad(ts[lp.end_target - 1].focus))) << "layer " << lp.layer << " ends at " << a1 / kDeg;
  }
}

TEST(PlanModes, RegionalArcsStayAtFocalDistance) {
  const Scenario& s = ogive();
  JobConfig job;
  std::vector<AzimuthRange> regions;
  for (int k = 0; k < 8; ++k) regions.push_back({0.3 + k * std::numbers::pi / 4, 0.3 + (k + 1) * std::numbers::pi / 4});
  const Plan plan = plan_from_points(s.result.plan.points, s.result.part, *s.result.index, s.result.slices,
                                     effective_plan_params(job), regions);
  const Eigen::Isometry3d to_shape = part_to_shape(s);
  const auto& ts = plan.path.targets;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const Target& t = ts[i];
    if (t.kind != TargetKind::clean) continue;
    const Eigen::Vector3d q = to_shape * t.position;
    const Eigen::Vector3d c = s.scan.truth.shape.closest_point(q);
    const double d = (q - c).norm() - job.plan.focal_mm;
    const double a = angle_deg(to_shape.linear() * t.tool_axis(), -s.scan.truth.shape.normal_at(c));
    EXPECT_LE(std::fabs(d), 0.5) << "target " << i << " layer " << t.layer << " region " << t.region << " slice " << t.slice;
    EXPECT_LE(a, 2.0) << "target " << i << " layer " << t.layer << " region " << t.region << " slice " << t.slice;
  }
}

TEST(PlanDeterminism, SamePlanWithOneAndTwoThreads) {
  const Scenario& s = ogive();
  PlanJsonOptions o;
  o.timestamp = false;
  set_thread_count(1);
  const JobResult a = run_pipeline(s.scan.cloud, s.job, "synth");
  set_thread_count(2);
  const JobResult b = run_pipeline(s.scan.cloud, s.job, "synth");
  set_thread_count(0);
  auto strip = [&](const JobResult& r) {
    auto j = plan_to_json(r, s.job, o);
    j.erase("stages");  // wall times
    return j.dump();
  };
  EXPECT_EQ(strip(a), strip(b));
  EXPECT_EQ(trajectory_csv(a), trajectory_csv(b));
}

TEST(PlanParams, BadValuesNameTheirKey) {
  PlanParams p;
  p.focal_mm = 0;
  try {
    validate(p);
    FAIL() << "L = 0 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("tool.focal_mm"), std::string::npos) << e.what();
  }
  p = {};
  p.transition_speed_factor = 1.5;
  EXPECT_THROW(validate(p), Error);
  p = {};
  p.chord_tol_mm = -1;
  EXPECT_THROW(validate(p), Error);
}

}  // namespace
}  // namespace cleanpath
namespace cleanpath {
namespace {
// The simulated footprint covers the scanned surface. What it misses (measured: 6-9 %) is mostly
// at band edges, where the per-point normal of a noisy scan (0.3 mm, PCA of 30 points) plus the
// meridian curvature exceed the 10 deg incidence limit, and around the holes and the apex the
// scanner never saw. Below 90 % the layers, the path or the footprint are wrong.
TEST(PlanCoverage, FootprintCoversTheScannedSurface) {
  const Scenario& s = ogive();
  const auto& cv = s.result.coverage;
  EXPECT_GE(cv.coverage_fraction, 0.90);
  EXPECT_LE(cv.overlap_fraction, 0.2);
  EXPECT_LE(cv.standoff_error_mm.max, 1.0);   // the focal point on the measured surface
  EXPECT_LE(cv.incidence_deg.max, 3.0);       // tool axis vs measured normal at measured cleaning targets
  ASSERT_EQ(s.result.layer_coverage.size(), s.result.slices.layers.size());
}
}  // namespace
}  // namespace cleanpath
