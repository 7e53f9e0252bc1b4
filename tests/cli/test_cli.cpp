// The CLI as a user meets it: global flags, help with defaults, info, convert, units warning,
// error lines and exit codes.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;
using test::run_cli;

namespace {
int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}
// A 20 x 20 grid with 5 mm spacing in the plane z = 7.
PointCloud grid_cloud(float scale = 1.f) {
  PointCloud c;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) c.positions.emplace_back(5.f * i * scale, 5.f * j * scale, 7.f * scale);
  return c;
}
}  // namespace

TEST(Cli, VersionAndHelp) {
  const auto v = run_cli({"--version"});
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_NE(v.out.find(CLEANPATH_VERSION_TEST), std::string::npos) << v.out;
  const auto h = run_cli({"--help"});
  EXPECT_EQ(h.exit_code, 0);
  for (const char* cmd : {"info", "convert", "synth", "filter", "job"})
    EXPECT_NE(h.out.find(cmd), std::string::npos) << cmd;
  // Subcommand help lists every option with its default.
  const auto hi = run_cli({"info", "--help"});
  EXPECT_EQ(hi.exit_code, 0);
  EXPECT_NE(hi.out.find("--sample-seed UINT=1"), std::string::npos) << hi.out;
}

TEST(Cli, UsageErrorsAreOneLineAndExitTwo) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{}, {"no-such-command"}, {"info"}, {"info", "a.ply", "--bogus"},
        {"--threads", "-3", "info", "x.ply"}}) {
    const auto r = run_cli(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_EQ(r.err.rfind("cleanpath: error: ", 0), 0u) << r.err;
  }
}

TEST(Cli, UnknownCommandIsNamed) {
  const auto r = run_cli({"--threads", "2", "fliter", "a.ply"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown command 'fliter'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("filter"), std::string::npos) << r.err;
}

TEST(Cli, InfoReportsCountsBoxAndSpacing) {
  test::TempDir dir;
  write_cloud(dir / "grid.ply", grid_cloud());
  const auto r = run_cli({"info", (dir / "grid.ply").string(), "--json", "--units", "mm"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["points"], 400);
  EXPECT_EQ(j["points_in_file"], 400);
  EXPECT_EQ(j["non_finite_dropped"], 0);
  EXPECT_NEAR(j["extent"][0].get<double>(), 95.0, 1e-4);
  EXPECT_NEAR(j["bbox"]["min"][2].get<double>(), 7.0, 1e-5);
  EXPECT_NEAR(j["median_nn_spacing"].get<double>(), 5.0, 1e-4);  // grid pitch
  const auto t = run_cli({"info", (dir / "grid.ply").string()});
  EXPECT_EQ(t.exit_code, 0);
  EXPECT_NE(t.out.find("points read     400"), std::string::npos) << t.out;
}

TEST(Cli, SmallExtentWarnsAboutMetresUnlessUnitsGiven) {
  test::TempDir dir;
  write_cloud(dir / "m.ply", grid_cloud(0.001f));  // 95 mm written as 0.095 "units"
  const auto warn = run_cli({"info", (dir / "m.ply").string()});
  EXPECT_EQ(warn.exit_code, 0);
  EXPECT_NE(warn.err.find("looks like metres"), std::string::npos) << warn.err;
  const auto metres = run_cli({"info", (dir / "m.ply").string(), "--units", "m", "--json"});
  EXPECT_EQ(metres.exit_code, 0);
  EXPECT_EQ(metres.err, "");
  EXPECT_NEAR(nlohmann::json::parse(metres.out)["extent"][0].get<double>(), 95.0, 1e-3);
  const auto inch = run_cli({"info", (dir / "m.ply").string(), "--units", "in", "--json"});
  EXPECT_NEAR(nlohmann::json::parse(inch.out)["extent"][0].get<double>(), 0.095 * 25.4, 1e-4);
  const auto bad = run_cli({"info", (dir / "m.ply").string(), "--units", "furlong"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("unknown units 'furlong'"), std::string::npos) << bad.err;
}

TEST(Cli, ConvertBetweenFormatsKeepsThePoints) {
  test::TempDir dir;
  const PointCloud c = grid_cloud();
  write_cloud(dir / "a.ply", c);
  for (const char* out : {"b.pcd", "c.xyz", "d.ply"}) {
    const auto r = run_cli({"convert", (dir / "a.ply").string(), (dir / out).string(), "--units", "mm"});
    ASSERT_EQ(r.exit_code, 0) << out << ": " << r.err;
    ReadOptions o;
    o.units = Units::mm;
    const PointCloud back = read_cloud(dir / out, o);
    ASSERT_EQ(back.size(), c.size()) << out;
    for (std::size_t i = 0; i < c.size(); ++i) EXPECT_EQ(back.positions[i], c.positions[i]) << out;
  }
  // Metres out: coordinates divided by 1000.
  ASSERT_EQ(run_cli({"convert", (dir / "a.ply").string(), (dir / "m.ply").string(), "--out-units", "m"}).exit_code, 0);
  ReadOptions o;
  o.units = Units::m;
  EXPECT_NEAR(read_cloud(dir / "m.ply", o).positions[21].x(), c.positions[21].x(), 1e-4);
}

TEST(Cli, FailedConvertLeavesNoOutput) {
  test::TempDir in, out;
  test::write_bytes(in / "bad.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000000\n"
                                    "property float x\nproperty float y\nproperty float z\nend_header\n");
  const auto r = run_cli({"convert", (in / "bad.ply").string(), (out / "x.pcd").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.ply"), std::string::npos) << r.err;
  EXPECT_TRUE(out.entries().empty());
  const auto unk = run_cli({"convert", (in / "bad.ply").string(), (out / "x.las").string()});
  EXPECT_EQ(unk.exit_code, 2);
  EXPECT_NE(unk.err.find("unknown file extension '.las'"), std::string::npos) << unk.err;
  EXPECT_TRUE(out.entries().empty());
}

TEST(ReadCloud, MeshSamplingErrorsNameTheMeshFile) {
  test::TempDir dir;
  // Three collinear vertices: a mesh of zero area cannot be sampled.
  test::write_bytes(dir / "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  ReadOptions o;
  o.units = Units::mm;
  try {
    read_cloud(dir / "flat.obj", o);
    FAIL() << "zero-area mesh accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("flat.obj"), std::string::npos) << e.what();
  }
}
