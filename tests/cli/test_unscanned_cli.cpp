// A scan that does not go all round the part, as a user runs it: the console, plan.json and the
// policies of plan.unscanned (skip, refuse, revolve).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cleanpath/cloud/synth.hpp"
#include "../support/test_support.hpp"

namespace cleanpath {
namespace {

struct OneSided {
  test::TempDir dir;
  std::string scan;
  SynthTruth truth;
  OneSided() {
    scan = (dir / "scan.ply").string();
    const auto r = test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "120000", "--views", "1", "--noise", "0.3",
                                  "--pose", "random"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    truth = read_truth(dir / "scan.truth.json");
  }
};

const OneSided& one_sided() {
  static const OneSided s;
  return s;
}

TEST(UnscannedCli, SkipSaysNotCleanedAndFiresOnlyOnThePart) {
  const OneSided& s = one_sided();
  const auto out = s.dir / "skip";
  // (One side: 98.4 % of the scanned side covered, below the coverage gate, which has its own tests.)
  const auto r = test::run_cli({"plan", s.scan, "-o", out.string(), "--set", "safety.min_coverage=0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("UNSCANNED"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("NOT CLEANED"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(test::read_bytes(out / "plan.json"));
  EXPECT_GT(double(j["unscanned"]["area_m2"]), 0.3 * s.truth.shape.area_mm2() * 1e-6);
  EXPECT_EQ(j["unscanned"]["policy"], "skip");
  EXPECT_GT(int(j["unscanned"]["arcs"]), 0);  // rings became arcs over the scanned side
  bool noted = false;
  for (const auto& n : j["notes"]) noted = noted || std::string(n).find("NOT CLEANED") != std::string::npos;
  EXPECT_TRUE(noted);
  // Every laser-on focal point on the real part (scan frame -> shape frame through the truth).
  Eigen::Matrix4d s2p;
  for (int k = 0; k < 16; ++k) s2p(k / 4, k % 4) = j["frames"]["scan_to_part"][k];
  const Eigen::Isometry3d part_to_shape = s.truth.pose.inverse() * Eigen::Isometry3d(s2p).inverse();
  std::size_t on = 0, off = 0;
  for (const auto& t : j["targets"]) {
    if (t["kind"] != "clean" || !(bool(t["laser"]) || t.contains("dwell_s"))) continue;
    ++on;
    const Eigen::Vector3d p{t["position_part"][0].get<double>(), t["position_part"][1].get<double>(),
                            t["position_part"][2].get<double>()};
    if (s.truth.shape.distance_to_surface(part_to_shape * p) > 2.0) ++off;
  }
  EXPECT_GT(on, 100u);
  EXPECT_EQ(off, 0u) << off << " of " << on << " laser-on targets are more than 2 mm from the true surface";
}

TEST(UnscannedCli, RefuseExitsThreeAndRevolveWarns) {
  const OneSided& s = one_sided();
  const auto refuse = test::run_cli({"plan", s.scan, "-o", (s.dir / "refuse").string(), "--set", "plan.unscanned=refuse"});
  EXPECT_EQ(refuse.exit_code, 3) << refuse.err;
  EXPECT_NE(refuse.err.find("unscanned"), std::string::npos) << refuse.err;
  const auto revolve =
      test::run_cli({"plan", s.scan, "-o", (s.dir / "revolve").string(), "--set", "plan.unscanned=revolve", "--set",
                     "safety.min_coverage=0"});  // one side: 92 % (the coverage gate has its own tests)
  EXPECT_EQ(revolve.exit_code, 0) << revolve.err;
  EXPECT_NE(revolve.out.find("NOT MEASURED"), std::string::npos) << revolve.out;
  const auto j = nlohmann::json::parse(test::read_bytes(s.dir / "revolve" / "plan.json"));
  std::size_t unmeasured = 0;
  for (const auto& t : j["targets"]) unmeasured += t.contains("measured") && !bool(t["measured"]) && bool(t["laser"]);
  EXPECT_GT(unmeasured, 0u);
  EXPECT_EQ(std::size_t(j["metrics"]["unmeasured_targets"]), unmeasured);
}

}  // namespace
}  // namespace cleanpath
