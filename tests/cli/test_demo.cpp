// `cleanpath demo` is the first thing a user runs: it must work end to end and be right.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;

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
  test::TempDir dir;
  for (const char* t : {"1", "2"})
    ASSERT_EQ(test::run_cli({"-q", "--threads", t, "demo", "-o", (dir / t).string(), "--points", "60000"}).exit_code, 0);
  for (const char* f : {"scan.ply", "filtered.ply", "align.json", "aligned.ply", "slices.ply", "slices.csv",
                        "unfolded.png"})
    EXPECT_EQ(test::read_bytes(dir / "1" / f), test::read_bytes(dir / "2" / f)) << f;
}
