// The coverage gate (issue 16, safety.min_coverage): a plan covering less of the measured surface
// than the minimum is refused (exit 3, no program), and the uncovered patches are listed where the
// user looks: the console, plan.json and the program headers when forced. The patches are checked
// against the coverage they come from: every uncovered measured sample in exactly one patch.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/verify/coverage.hpp"
#include "../support/test_support.hpp"

namespace cleanpath {
namespace {

const JobResult& ogive_plan() {
  static const JobResult r = [] {
    SynthParams sp;
    sp.shape.kind = RadomeShapeKind::tangent_ogive;
    sp.shape.length_mm = 1000;
    sp.shape.diameter_mm = 800;
    sp.points = 60000;
    sp.noise_mm = 0.3;
    sp.holes = 3;  // three scan gaps: patches the plan cannot clean
    sp.seed = 4;
    JobConfig job;
    job.safety.min_coverage = 0;
    return run_pipeline(synth_radome(sp).cloud, job, "ogive");
  }();
  return r;
}

TEST(CoverageGate, PatchesHoldEveryUncoveredMeasuredSampleOnce) {
  const JobResult& r = ogive_plan();
  const SurfaceSamples& ss = r.coverage.samples;
  double uncovered = 0;
  for (std::size_t i = 0; i < ss.positions.size(); ++i)
    if (ss.measured[i] && r.coverage.sample_count[i] == 0) uncovered += ss.area_mm2[i];
  ASSERT_GT(uncovered, 0.0);
  double listed = 0;
  for (const UncoveredPatch& p : r.uncovered) {
    listed += p.area_mm2;
    EXPECT_GE(p.centre.z(), p.z_min_mm - 1e-6);
    EXPECT_LE(p.centre.z(), p.z_max_mm + 1e-6);
    EXPECT_GT(p.azimuth_end_deg, p.azimuth_begin_deg);
    EXPECT_LE(p.azimuth_end_deg - p.azimuth_begin_deg, 360.0);
  }
  EXPECT_NEAR(listed, uncovered, 1e-6 * uncovered);
  EXPECT_NEAR(listed, (1 - r.coverage.coverage_fraction) * r.coverage.measured_area_m2 * 1e6, 1e-6 * uncovered);
  EXPECT_TRUE(std::is_sorted(r.uncovered.begin(), r.uncovered.end(),
                             [](const UncoveredPatch& a, const UncoveredPatch& b) { return a.area_mm2 > b.area_mm2; }));
  // The description says where: a band all round is not "azimuth 0..0".
  UncoveredPatch band;
  band.area_mm2 = 2358, band.azimuth_begin_deg = 0, band.azimuth_end_deg = 360, band.z_min_mm = 13, band.z_max_mm = 21;
  EXPECT_EQ(describe(band), "23.6 cm2 all round, height 13..21 mm");
  band.azimuth_begin_deg = 350, band.azimuth_end_deg = 372;
  EXPECT_EQ(describe(band), "23.6 cm2 at azimuth 350..12 deg through 0, height 13..21 mm");
  // Patches are separate: no sample of one within the link distance of another's is possible, so two
  // patches' centres are never the same point.
  for (std::size_t i = 1; i < r.uncovered.size(); ++i)
    EXPECT_GT((r.uncovered[i].centre - r.uncovered[i - 1].centre).norm(), 1e-6);
}

TEST(CoverageGate, BelowTheMinimumTheCliRefusesAndListsThePatches) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "80000", "--views", "4", "--noise", "0.3",
                           "--pose", "random"})
                .exit_code,
            0);
  // The adaptive layering (equal slant bands that abut, out-of-focus line ends) without the touch-up
  // pass misses 1.3 % of this scan: below the default 99.5 %, refused, with the patches. (The focus
  // layering covers 100.00 % of it.)
  // (h = 120 as test_plan_cli: with h = 100 this scan's first layer transition loops below the rim
  // and the clearance check refuses it; DEVELOPERS.md, known problems.)
  const auto refused = test::run_cli({"plan", scan, "-o", (dir / "a").string(), "--set", "segment.h_mm=120", "--set",
                                      "segment.layering=adaptive", "--set", "plan.touch_up=false"});
  EXPECT_EQ(refused.exit_code, 3) << refused.err;
  EXPECT_NE(refused.err.find("is below safety.min_coverage 99.50 %"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("  uncovered: "), std::string::npos) << refused.err;
  const auto j = nlohmann::json::parse(test::read_bytes(dir / "a/plan.json"));
  EXPECT_EQ(j["verdict"], "refused");
  EXPECT_FALSE(j["safety"]["ok"].get<bool>());
  ASSERT_EQ(j["safety"]["plan_failures"].size(), 1u);
  EXPECT_EQ(j["safety"]["min_coverage"], 0.995);
  ASSERT_GT(j["uncovered"].size(), 0u);
  const auto& p = j["uncovered"][0];
  EXPECT_GT(p["area_mm2"].get<double>(), 0.0);
  EXPECT_EQ(p["z_mm"].size(), 2u);
  EXPECT_EQ(p["azimuth_deg"].size(), 2u);
  bool noted = false;  // the report lists the notes: the patches are among them
  for (const auto& n : j["notes"]) noted = noted || n.get<std::string>().rfind("uncovered: ", 0) == 0;
  EXPECT_TRUE(noted) << j["notes"].dump();
  // The gate off: the same plan passes.
  const auto passed = test::run_cli({"plan", scan, "-o", (dir / "b").string(), "--set", "segment.h_mm=120", "--set",
                                     "segment.layering=adaptive", "--set", "plan.touch_up=false", "--set", "safety.min_coverage=0"});
  EXPECT_EQ(passed.exit_code, 0) << passed.err;
  const auto k = nlohmann::json::parse(test::read_bytes(dir / "b/plan.json"));
  EXPECT_TRUE(k["safety"]["plan_failures"].empty());
  EXPECT_EQ(k["uncovered"].size(), j["uncovered"].size()) << "the patches are reported whatever the gate";
  EXPECT_EQ(k["touch_up"]["arcs"], 0);

  // The default: the touch-up pass cleans the patches of >= 100 mm2, says so, and what it leaves is
  // smaller than any of them.
  const auto touched = test::run_cli({"plan", scan, "-o", (dir / "c").string(), "--set", "segment.h_mm=120", "--set",
                                      "segment.layering=adaptive", "--set", "safety.min_coverage=0"});
  EXPECT_EQ(touched.exit_code, 0) << touched.err;
  EXPECT_NE((touched.out + touched.err).find("touch-up"), std::string::npos) << touched.out << touched.err;
  const auto t = nlohmann::json::parse(test::read_bytes(dir / "c/plan.json"));
  EXPECT_GT(t["touch_up"]["arcs"].get<int>(), 0);
  EXPECT_GT(t["metrics"]["coverage_fraction"].get<double>(), k["metrics"]["coverage_fraction"].get<double>());
  std::size_t flagged = 0;
  for (const auto& e : t["targets"]) flagged += e.value("touch_up", false) ? 1 : 0;
  EXPECT_EQ(flagged, t["touch_up"]["targets"].get<std::size_t>());
  double before = 0, after = 0;
  for (const auto& p : k["uncovered"]) before += p["area_mm2"].get<double>();
  for (const auto& p : t["uncovered"]) after += p["area_mm2"].get<double>();
  EXPECT_LT(after, 0.5 * before);
}

}  // namespace
}  // namespace cleanpath
