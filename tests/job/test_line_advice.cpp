// The galvo line advice (job/pipeline.cpp): where the part curves so that the line leaves the depth
// of focus, the plan suggests a shorter line. The advice is checked against what it promises: the
// squat dome planned again with the suggested line still covers >= 99.5 % of the TRUE surface, with less
// overlap and a higher laser-on rate; a slender ogive, whose line stays in focus, gets no advice.
#include <gtest/gtest.h>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "support/true_surface.hpp"

namespace cleanpath {
namespace {

SynthResult scan_of(RadomeShapeKind kind, double length, double diameter) {
  SynthParams sp;
  sp.shape.kind = kind;
  sp.shape.length_mm = length;
  sp.shape.diameter_mm = diameter;
  sp.points = 100000;
  sp.noise_mm = 0.3;
  sp.pose = "random";
  sp.seed = 3;
  return synth_radome(sp);
}

TEST(LineAdvice, ASquatDomeGetsAShorterLineThatStillCoversItWithLessOverlapAndFaster) {
  RadomeShape dome;
  dome.kind = RadomeShapeKind::ellipsoid;
  dome.length_mm = 500;
  dome.diameter_mm = 900;
  const SynthResult scan = scan_of(dome.kind, dome.length_mm, dome.diameter_mm);
  JobConfig job;
  const JobResult r = run_pipeline(scan.cloud, job, "dome");
  // The in-focus band of a 100 mm line at +-2 mm depth on the dome's 405-555 mm meridian radius:
  // 2 sqrt(2 rho 2) = 80-94 mm, less the layering's allowances: the suggestion lies in [70, 90] mm.
  ASSERT_GT(r.suggested_line_mm, 0.0);
  EXPECT_GE(r.suggested_line_mm, 70.0);
  EXPECT_LE(r.suggested_line_mm, 90.0);
  ASSERT_EQ(r.plan_advice.size(), 1u);
  bool noted = false;
  for (const std::string& n : r.plan.notes) noted = noted || n == r.plan_advice.front();
  EXPECT_TRUE(noted);

  JobConfig shorter = job;
  shorter.segment.h_mm = r.suggested_line_mm;
  const JobResult s = run_pipeline(scan.cloud, shorter, "dome");
  const auto truth = [&](const JobResult& x, const JobConfig& j) {
    const test::TrueSamples ts = test::true_samples(dome, x.frame.scan_to_part * scan.truth.pose, 2.5);
    return test::true_coverage(ts, x, coverage_params(j), dome.length_mm);
  };
  const test::TrueCoverage a = truth(r, job), b = truth(s, shorter);
  // Issue 16's target still met (measured 99.76 % against 99.99 % with the 100 mm line: the line's
  // ends no longer overshoot the planned reach, which was margin).
  EXPECT_GE(b.coverage, 0.995);
  EXPECT_LT(b.overlap, a.overlap);
  EXPECT_GT(s.plan.metrics.laser_on_rate_m2_per_h, 1.05 * r.plan.metrics.laser_on_rate_m2_per_h);
  EXPECT_EQ(s.suggested_line_mm, 0.0) << "the suggested line is in focus: no further advice";
}

TEST(LineAdvice, ALineInFocusGetsNone) {
  const SynthResult scan = scan_of(RadomeShapeKind::tangent_ogive, 1500, 1000);
  const JobResult r = run_pipeline(scan.cloud, JobConfig{}, "ogive");
  EXPECT_EQ(r.suggested_line_mm, 0.0);
  EXPECT_TRUE(r.plan_advice.empty());
}

}  // namespace
}  // namespace cleanpath
