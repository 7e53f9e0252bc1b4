// `cleanpath place` as a user runs it: synth a scan, search the placement, plan the nominal cell with
// robot.placement and read what every output says about it (NOT CALIBRATED).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

#include "../support/test_support.hpp"

namespace cleanpath {
namespace {

TEST(PlaceCli, WritesAPlacementThatPlansAsANominalCellMarkedNotCalibrated) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "40000", "--views", "4", "--noise", "0.3",
                           "--pose", "random"})
                .exit_code,
            0);
  const std::string yaml = (dir / "placement.yaml").string();
  const std::vector<std::string> tool = {"--set", "tool.mount_tilt_deg=30", "--set", "safety.min_coverage=0"};
  std::vector<std::string> args = {"place", scan, "-o", yaml, "--distance-min", "1800", "--distance-max", "2600",
                                   "--distance-step", "200", "--height-min", "-200", "--height-max", "400",
                                   "--height-step", "200", "--path-screen", "6", "--verify", "2"};
  args.insert(args.end(), tool.begin(), tool.end());
  const auto p = test::run_cli(args);
  ASSERT_EQ(p.exit_code, 0) << p.err << p.out;
  EXPECT_NE(p.out.find("wrote " + yaml), std::string::npos) << p.out;
  const std::string text = test::read_bytes(yaml);
  for (const char* k : {"part_to_robot:", "distance_mm:", "height_mm:", "psi_deg:", "regions:", "reachable_fraction: 1.000000",
                        "min_j5_deg:", "min_limit_margin_deg:", "cycle_time_s:", "cycle_time_turntable_s:", "verified: true"})
    EXPECT_NE(text.find(k), std::string::npos) << k << "\n" << text;

  // The nominal cell, planned: every program header, plan.json and the report say NOT CALIBRATED.
  std::vector<std::string> plan = {"plan", scan, "-o", (dir / "out").string(), "--no-timestamp", "--set",
                                   "robot.placement=" + yaml};
  plan.insert(plan.end(), tool.begin(), tool.end());
  const auto r = test::run_cli(plan);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const std::string line = "NOT CALIBRATED: nominal placement from " + yaml;
  EXPECT_NE(r.out.find(line), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(test::read_bytes(dir / "out/plan.json"));
  EXPECT_EQ(j["robot"]["calibrated"], false);
  EXPECT_EQ(j["robot"]["not_calibrated"], line);
  EXPECT_FALSE(j.contains("placement_advice"));  // every target reached: nothing to advise
  for (const auto& t : j["targets"]) ASSERT_TRUE(bool(t["reachable"]));
  EXPECT_NE(test::read_bytes(dir / "out/report.html").find(line), std::string::npos);
  int files = 0;
  for (const auto& d : {"rapid", "krl", "urscript", "csv"})
    for (const auto& e : std::filesystem::directory_iterator(dir / "out" / d)) {
      ++files;
      EXPECT_NE(test::read_bytes(e.path()).find(line), std::string::npos) << e.path();
    }
  EXPECT_GE(files, 4);

  // Both robot frames at once: one error naming both keys, nothing written.
  const auto both = test::run_cli({"plan", scan, "-o", (dir / "both").string(), "--set", "robot.placement=" + yaml, "--set",
                                   "robot.calibration=[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]"});
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_NE(both.err.find("robot.calibration (inline) and robot.placement (" + yaml + ") are both set"), std::string::npos)
      << both.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "both/plan.json"));
}

}  // namespace
}  // namespace cleanpath
