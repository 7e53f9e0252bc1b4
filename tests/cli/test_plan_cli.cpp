// `cleanpath plan` as a user runs it: synth a scan, plan it, read plan.json back.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "../support/test_support.hpp"

namespace cleanpath {
namespace {

TEST(PlanCli, WritesPlanJsonWithTheSchemaAndTrajectoryCsv) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "80000", "--views", "4", "--noise", "0.3",
                           "--pose", "random"})
                .exit_code,
            0);
  const auto r = test::run_cli({"plan", scan, "-o", (dir / "out").string(), "--set", "segment.h_mm=120"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("m2/h"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(test::read_bytes(dir / "out/plan.json"));
  EXPECT_EQ(j["units"], "mm");
  ASSERT_EQ(j["frames"]["scan_to_part"].size(), 16u);
  ASSERT_EQ(j["frames"]["part_to_robot"].size(), 16u);
  EXPECT_EQ(j["job"]["segment.h_mm"], 120);
  ASSERT_GT(j["layers"].size(), 3u);
  for (const auto& L : j["layers"])
    for (const auto& s : L["slices"]) {
      EXPECT_TRUE(s.contains("id") && s.contains("points") && s.contains("centroid") && s.contains("normal"));
      EXPECT_NEAR(std::hypot(double(s["normal"][0]), double(s["normal"][1]), double(s["normal"][2])), 1.0, 1e-9);
    }
  ASSERT_GT(j["targets"].size(), 100u);
  for (const auto& t : j["targets"]) {
    for (const char* k : {"position", "quaternion", "position_part", "tool_axis_part", "layer", "kind", "speed_mm_s", "laser"})
      ASSERT_TRUE(t.contains(k)) << k;
    const double w = t["quaternion"][0], x = t["quaternion"][1], y = t["quaternion"][2], z = t["quaternion"][3];
    EXPECT_NEAR(w * w + x * x + y * y + z * z, 1.0, 1e-12);
    EXPECT_GT(double(t["speed_mm_s"]), 0);
  }
  for (const char* k : {"surface_area_m2", "cycle_time_s", "efficiency_m2_per_h", "utilisation"})
    EXPECT_GT(double(j["metrics"][k]), 0) << k;
  const std::string csv = test::read_bytes(dir / "out/trajectory.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), static_cast<long>(j["targets"].size()) + 1);
}

TEST(PlanCli, PrintDefaultJobListsEveryKey) {
  const auto r = test::run_cli({"plan", "--print-default-job"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* k : {"focal_mm", "normal_k", "transition_speed_factor", "chord_tol_mm", "rep_rate_khz", "h_mm"})
    EXPECT_NE(r.out.find(k), std::string::npos) << k;
}

TEST(PlanCli, BadValueIsOneLineExit2AndNothingWritten) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "20000"}).exit_code, 0);
  const auto r = test::run_cli({"plan", scan, "-o", (dir / "out").string(), "--set", "tool.focal_mm=0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("tool.focal_mm"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

// A calibration written with `calibrate --accept` although one pair was 30 mm off records its RMS;
// `plan` refuses it against safety.max_calibration_rms_mm (default 1 mm) before reading the scan.
TEST(PlanCli, ACalibrationOverTheRmsLimitIsRefused) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "20000"}).exit_code, 0);
  // Seven pairs on a 600 mm dome, robot = scan + (2200, 0, 25) mm, the fourth mistyped by 30 mm.
  std::string csv = "cloud_x,cloud_y,cloud_z,robot_x,robot_y,robot_z\n";
  for (int i = 0; i < 7; ++i) {
    const double az = 0.9 * i, el = 0.15 + 0.2 * i;
    const double x = 600 * std::cos(el) * std::cos(az), y = 600 * std::cos(el) * std::sin(az), z = 600 * std::sin(el);
    csv += fmt::format("{},{},{},{},{},{}\n", x, y, z, x + 2200 + (i == 3 ? 30 : 0), y, z + 25);
  }
  test::write_bytes(dir / "pairs.csv", csv);
  const std::string calib = (dir / "calib.yaml").string();
  ASSERT_EQ(test::run_cli({"calibrate", (dir / "pairs.csv").string(), "-o", calib}).exit_code, 2);
  const auto accepted = test::run_cli({"-q", "calibrate", (dir / "pairs.csv").string(), "-o", calib, "--accept"});
  ASSERT_EQ(accepted.exit_code, 0) << accepted.err;
  const auto rms = [&] {
    const std::string y = test::read_bytes(calib);
    return std::strtod(y.c_str() + y.find("rms_mm: ") + 8, nullptr);
  }();
  ASSERT_GT(rms, 1.0);

  const auto r = test::run_cli({"plan", scan, "-o", (dir / "out").string(), "--set", "robot.calibration=" + calib});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("cleanpath: error: " + calib + ": ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(fmt::format("RMS residual {:.4g} mm", rms)), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("safety.max_calibration_rms_mm = 1 mm"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  // Raising the limit above the recorded RMS lets the same job past the check (and only that).
  const auto raised = test::run_cli({"-q", "plan", scan, "-o", (dir / "out2").string(), "--set", "robot.calibration=" + calib,
                                     "--set", fmt::format("safety.max_calibration_rms_mm={}", 2 * rms)});
  EXPECT_NE(raised.exit_code, 2) << raised.err;
  EXPECT_EQ(raised.err.find("max_calibration_rms_mm"), std::string::npos) << raised.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "out2" / "plan.json"));
}

}  // namespace
}  // namespace cleanpath

namespace cleanpath {
namespace {
TEST(CompareLayeringCli, BothModesSideBySide) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "60000", "--noise", "0.2"}).exit_code, 0);
  const auto r = test::run_cli({"compare-layering", scan, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["layering"], "paper");
  EXPECT_EQ(j[1]["layering"], "adaptive");
  for (const auto& m : j) {
    EXPECT_GT(double(m["coverage_fraction"]), 0.5);
    EXPECT_LE(double(m["coverage_fraction"]), 1.0);
    EXPECT_GT(double(m["cycle_time_s"]), 0);
  }
}
}  // namespace
}  // namespace cleanpath
