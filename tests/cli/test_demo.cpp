// `cleanpath demo` is the first thing a user runs: it must work end to end and be right.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;
namespace fs = std::filesystem;

TEST(Demo, WritesEveryStageOutputAndFindsTheTrueAxis) {
  test::TempDir dir;
  const auto r = test::run_cli({"demo", "-o", dir.path().string(), "--points", "120000"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"scan.ply", "scan.truth.json", "filtered.ply", "align.json", "aligned.ply",
                        "slices.ply", "slices.csv", "unfolded.png", "summary.txt"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  EXPECT_NE(r.out.find("outputs in"), std::string::npos);

  // The aligned cloud lies on the true surface in the part frame: axis +z, base at z = 0.
  const SynthTruth truth = read_truth(dir / "scan.truth.json");
  ReadOptions o;
  o.units = Units::mm;
  const PointCloud part = read_cloud(dir / "aligned.ply", o);
  ASSERT_GT(part.size(), 10000u);
  // Residual distance to the analytic surface: noise is 0.3 mm (voxel centroids average it down),
  // alignment errors of 0.2 deg over a 600 mm lever would add ~2 mm, so a median under 1 mm
  // means the frame is right.
  std::vector<double> dist;
  for (std::size_t i = 0; i < part.size(); i += 7)
    dist.push_back(truth.shape.distance_to_surface(part.positions[i].cast<double>()));
  std::nth_element(dist.begin(), dist.begin() + dist.size() / 2, dist.end());
  EXPECT_LT(dist[dist.size() / 2], 1.0);

  // Slices cover the whole filtered cloud.
  const std::string csv = test::read_bytes(dir / "slices.csv");
  std::size_t lines = 0, total = 0;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    ++lines;
    std::istringstream f(line);
    std::string id, layer, sector, points;
    std::getline(f, id, ',');
    std::getline(f, layer, ',');
    std::getline(f, sector, ',');
    std::getline(f, points, ',');
    total += std::stoul(points);
  }
  EXPECT_GT(lines, 50u);
  EXPECT_EQ(total, part.size());
}

TEST(Demo, BadJobOverrideFailsCleanly) {
  test::TempDir dir;
  const auto r = test::run_cli({"demo", "-o", (dir / "out").string(), "--set", "segment.h_mm=-1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("segment.h_mm"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

TEST(Demo, SameBytesWithOneAndTwoThreads) {
  // --no-timestamp promises byte-identical reruns: every file of the folder (summary.txt too),
  // whatever the thread count. The lists of files are compared first, so that a file missing from
  // both runs cannot pass as "" == "".
  test::TempDir dir;
  for (const char* t : {"1", "2"})
    ASSERT_EQ(test::run_cli({"-q", "--threads", t, "demo", "-o", (dir / t).string(), "--points", "60000",
                             "--no-timestamp", "--set", "output.surface_ply=true"})
                  .exit_code,
              0);
  auto files = [&](const fs::path& root) {
    std::vector<std::string> names;
    for (const auto& e : fs::recursive_directory_iterator(root))
      if (e.is_regular_file()) names.push_back(fs::relative(e.path(), root).generic_string());
    std::sort(names.begin(), names.end());
    return names;
  };
  const std::vector<std::string> one = files(dir / "1");
  ASSERT_EQ(one, files(dir / "2"));
  for (const char* f : {"scan.ply", "filtered.ply", "align.json", "aligned.ply", "slices.ply", "slices.csv",
                        "unfolded.png", "trajectory.csv", "calib.yaml", "surface.ply", "report.html", "preview.png",
                        "rapid/cleanpath.mod", "krl/cleanpath.src", "krl/cleanpath.dat", "urscript/cleanpath.script",
                        "csv/cleanpath.csv", "plan.json", "summary.txt"})
    EXPECT_NE(std::find(one.begin(), one.end(), f), one.end()) << f << " is missing";
  for (const std::string& f : one) {
    const std::string bytes = test::read_bytes(dir / "1" / f);
    EXPECT_FALSE(bytes.empty() && f != ".cleanpath-outputs") << f << " is empty";
    EXPECT_EQ(bytes, test::read_bytes(dir / "2" / f)) << f;
  }
}

TEST(Demo, PlansCalibratesAndWritesControllerProgramsThatPassTheChecker) {
  test::TempDir dir;
  const auto r = test::run_cli({"demo", "-o", dir.path().string(), "--points", "150000"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("m2/h"), std::string::npos);
  const auto j = nlohmann::json::parse(test::read_bytes(dir / "plan.json"));
  ASSERT_TRUE(j.contains("robot"));
  EXPECT_EQ(j["robot"]["model"], "IRB6700-200/2.60");
  EXPECT_EQ(j["robot"]["tcp"].size(), 7u);
  EXPECT_EQ(j["robot"]["base_to_wobj"].size(), 16u);
  EXPECT_TRUE(j["safety"]["ok"]);
  EXPECT_DOUBLE_EQ(double(j["metrics"]["reachable_fraction"]), 1.0);
  for (const auto& t : j["targets"]) {
    ASSERT_TRUE(t.contains("joints_deg"));
    ASSERT_EQ(t["joints_deg"].size(), 6u);
    // ABB IRB 6700 limits (deg): J1 +-170, J2 -65..85, J3 -180..70, J5 +-130.
    EXPECT_LE(std::fabs(double(t["joints_deg"][0])), 170.0);
    EXPECT_GE(double(t["joints_deg"][1]), -65.0);
    EXPECT_LE(double(t["joints_deg"][1]), 85.0);
    EXPECT_LE(std::fabs(double(t["joints_deg"][4])), 130.0);
  }
  std::vector<std::string> args = {"check-program"};
  for (const char* d : {"rapid", "krl", "urscript", "csv"})
    for (const auto& e : std::filesystem::directory_iterator(dir / d)) args.push_back(e.path().string());
  ASSERT_GT(args.size(), 4u);
  const auto c = test::run_cli(args);
  EXPECT_EQ(c.exit_code, 0) << c.err;
  for (const char* f : {"report.html", "preview.png", "calib.yaml", "trajectory.csv"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
}

TEST(Demo, FailingSafetyGateWritesNoProgramAndExitsThree) {
  test::TempDir dir;
  // A 1 mm workspace box far from the part: every target is outside it.
  const auto r = test::run_cli({"-q", "demo", "-o", dir.path().string(), "--points", "60000", "--set",
                                "safety.workspace=[0, 0, 0, 1, 1, 1]"});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("workspace"), std::string::npos) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "plan.json"));
  EXPECT_TRUE(std::filesystem::exists(dir / "report.html"));
  EXPECT_FALSE(std::filesystem::exists(dir / "rapid"));
  const auto j = nlohmann::json::parse(test::read_bytes(dir / "plan.json"));
  EXPECT_FALSE(j["safety"]["ok"]);
  EXPECT_GT(j["safety"]["violations"].size(), 0u);
}
