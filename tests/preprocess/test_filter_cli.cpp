// `cleanpath filter` as a user runs it: stage report, JSON, same bytes for 1 and 2 threads, and
// bad input giving exit 2, one error line and no output file.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "brute_force.hpp"
#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/preprocess/preprocess.hpp"
#include "support/test_support.hpp"

namespace cleanpath::test {
namespace {

std::filesystem::path write_scan(const TempDir& dir) {
  const auto path = dir / "scan.ply";
  write_cloud(path, shell_cloud(20000, 200, 31));
  return path;
}

TEST(FilterCli, JsonReportsEveryStageAndMatchesTheLibrary) {
  TempDir dir;
  const auto in = write_scan(dir);
  const auto r = run_cli({"filter", in.string(), (dir / "out.ply").string(), "--voxel", "2", "--sor-k", "20", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["points_read"], 20200);
  ASSERT_EQ(j["stages"].size(), 2u);
  EXPECT_EQ(j["stages"][0]["name"], "voxel_grid");
  EXPECT_EQ(j["stages"][1]["name"], "outlier_removal");
  PreprocessParams p;
  p.voxel.leaf_mm.setConstant(2.0);
  p.sor.k = 20;
  const PreprocessResult want = preprocess(read_cloud(in), p);
  EXPECT_EQ(j["stages"][0]["points_out"], want.stages[0].points_out);
  EXPECT_EQ(j["stages"][1]["points_out"], want.stages[1].points_out);
  EXPECT_EQ(j["points_written"], want.cloud.size());
  EXPECT_EQ(read_cloud(dir / "out.ply").positions, want.cloud.positions);
}

TEST(FilterCli, TextReportAndDisabledStages) {
  TempDir dir;
  const auto in = write_scan(dir);
  auto r = run_cli({"filter", in.string(), (dir / "out.ply").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("voxel_grid"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("outlier_removal"), std::string::npos) << r.out;
  r = run_cli({"filter", in.string(), (dir / "out2.ply").string(), "--voxel", "0", "--no-sor", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["stages"].empty());
  EXPECT_EQ(j["points_written"], 20200);
  r = run_cli({"filter", in.string(), (dir / "out3.ply").string(), "--voxel-xyz", "2,3,4", "--no-sor", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  PreprocessParams p;
  p.voxel.leaf_mm = Eigen::Vector3d(2, 3, 4);
  p.sor.enabled = false;
  EXPECT_EQ(nlohmann::json::parse(r.out)["points_written"], preprocess(read_cloud(in), p).cloud.size());
}

TEST(FilterCli, SameBytesWithOneAndTwoThreads) {
  TempDir dir;
  const auto in = write_scan(dir);
  ASSERT_EQ(run_cli({"--threads", "1", "-q", "filter", in.string(), (dir / "a.ply").string()}).exit_code, 0);
  ASSERT_EQ(run_cli({"--threads", "2", "-q", "filter", in.string(), (dir / "b.ply").string()}).exit_code, 0);
  EXPECT_EQ(read_bytes(dir / "a.ply"), read_bytes(dir / "b.ply"));
}

void expect_exit2(const std::vector<std::string>& extra, const std::string& part, bool empty_scan = false) {
  TempDir dir;
  TempDir out;
  std::filesystem::path in = write_scan(dir);
  if (empty_scan) {
    in = dir / "empty.xyz";
    write_bytes(in, "");
  }
  std::vector<std::string> args{"filter", in.string(), (out / "o.ply").string()};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto r = run_cli(args);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.err.rfind("cleanpath: error: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(part), std::string::npos) << r.err;
  EXPECT_TRUE(out.entries().empty());
}

TEST(FilterCli, BadInputExitsTwoWithOneLineAndNoOutput) {
  expect_exit2({"--voxel", "-1"}, "--voxel -1: every leaf size must be a finite number > 0 mm");
  expect_exit2({"--voxel-xyz", "3,0,3"}, "every leaf size must be a finite number > 0 mm");
  expect_exit2({"--voxel-xyz", "3,3"}, "expected three numbers X,Y,Z");
  expect_exit2({"--voxel-xyz", "3,x,3"}, "'x' is not a number");
  expect_exit2({"--voxel", "2", "--voxel-xyz", "1,1,1"}, "give one of them, not both");
  expect_exit2({"--sor-k", "0"}, "--sor-k: must be >= 1, got 0");
  expect_exit2({"--sor-std", "-1"}, "--sor-std: must be a finite number >= 0");
  expect_exit2({"--sor-k", "30000"}, "needs at least 30001");
  expect_exit2({}, "", true);
  const auto r = run_cli({"filter", "/nonexistent/scan.ply", "/tmp/never.ply"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("/nonexistent/scan.ply"), std::string::npos) << r.err;
}

TEST(Preprocess, StagesAndErrors) {
  const PointCloud c = shell_cloud(5000, 50, 3);
  const PreprocessResult r = preprocess(c, {});
  ASSERT_EQ(r.stages.size(), 2u);
  EXPECT_EQ(r.stages[0].points_in, c.size());
  EXPECT_EQ(r.stages[1].points_in, r.stages[0].points_out);
  EXPECT_EQ(r.stages[1].points_out, r.cloud.size());
  EXPECT_THROW(preprocess(PointCloud{}, {}), Error);
  PreprocessParams bad;
  bad.sor.k = 0;
  EXPECT_THROW(preprocess(c, bad), Error);
  bad = {};
  bad.sor.std_mul = -2;
  EXPECT_THROW(preprocess(c, bad), Error);
  bad = {};
  bad.voxel.leaf_mm.x() = std::nan("");
  EXPECT_THROW(preprocess(c, bad), Error);
  PreprocessParams off;
  off.voxel.leaf_mm.setZero();
  off.sor.enabled = false;
  const PreprocessResult same = preprocess(c, off);
  EXPECT_TRUE(same.stages.empty());
  EXPECT_EQ(same.cloud.positions, c.positions);
}

}  // namespace
}  // namespace cleanpath::test
