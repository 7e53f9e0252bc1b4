// slices.ply, slices.csv, unfolded.png (paper 2.2.2, Fig. 8) and the `cleanpath segment` CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/segment/segment.hpp"
#include "cleanpath/segment/slices_io.hpp"
#include "radome_fixture.hpp"
#include "support/test_support.hpp"

namespace cleanpath {
namespace {

using test::TestRadome;

const PointCloud& small_radome() {
  static const PointCloud c = test::sample_radome({TestRadome::Kind::ellipsoid, 300, 500}, 40000, 0.2, 21);
  return c;
}
const Slices& small_slices() {
  static const Slices s = segment(small_radome(), {});
  return s;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(SliceColor, StableAndDistinct) {
  EXPECT_EQ(slice_color(7), slice_color(7));
  std::set<std::tuple<int, int, int>> seen;
  for (int id = 0; id < 1000; ++id) {
    const Rgb c = slice_color(id), d = slice_color(id + 1);
    seen.insert({c.r, c.g, c.b});
    // Consecutive ids (neighbouring sectors) differ clearly.
    const int dist = std::abs(c.r - d.r) + std::abs(c.g - d.g) + std::abs(c.b - d.b);
    EXPECT_GT(dist, 60) << "ids " << id << ", " << id + 1;
  }
  EXPECT_EQ(seen.size(), 1000u) << "the first 1000 slices have distinct colours";
}

TEST(SlicesCsv, OneRowPerSliceAndPointsAddUp) {
  const Slices& s = small_slices();
  const auto lines = lines_of(slices_csv(s));
  ASSERT_EQ(lines.size(), s.slices.size() + 1);
  EXPECT_EQ(lines[0],
            "id,layer,sector,points,centroid_x,centroid_y,centroid_z,area_mm2,angle_min_deg,angle_max_deg");
  std::size_t total = 0;
  for (std::size_t k = 1; k < lines.size(); ++k) {
    int id, layer, sector;
    std::size_t pts;
    double cx, cy, cz, area, a0, a1;
    ASSERT_EQ(std::sscanf(lines[k].c_str(), "%d,%d,%d,%zu,%lf,%lf,%lf,%lf,%lf,%lf", &id, &layer, &sector,
                          &pts, &cx, &cy, &cz, &area, &a0, &a1),
              10)
        << lines[k];
    EXPECT_EQ(id, static_cast<int>(k - 1));
    EXPECT_NEAR(cz, s.slices[k - 1].centroid.z(), 5e-4);
    EXPECT_GT(area, 0);
    EXPECT_LT(a0, a1);
    total += pts;
  }
  EXPECT_EQ(total, small_radome().size());
}

TEST(SlicesPly, EveryPointCarriesItsSliceColour) {
  test::TempDir dir;
  const Slices& s = small_slices();
  write_slices_ply(dir / "slices.ply", small_radome(), s);
  const PointCloud back = read_cloud(dir / "slices.ply");
  ASSERT_EQ(back.size(), small_radome().size());
  ASSERT_TRUE(back.has_colors());
  for (std::size_t i = 0; i < back.size(); i += 97) {
    EXPECT_EQ(back.colors[i], slice_color(s.point_slice[i]));
    EXPECT_EQ(back.positions[i], small_radome().positions[i]);
  }
}

std::uint32_t be32(const std::vector<std::uint8_t>& b, std::size_t at) {
  return (std::uint32_t(b[at]) << 24) | (std::uint32_t(b[at + 1]) << 16) | (std::uint32_t(b[at + 2]) << 8) |
         b[at + 3];
}

TEST(UnfoldedPng, IsAPngOfThePlotSizeAndDeterministic) {
  const std::vector<std::uint8_t> png = unfolded_png(small_radome(), small_slices());
  ASSERT_GT(png.size(), 33u);
  const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a};
  EXPECT_TRUE(std::equal(sig, sig + 8, png.begin()));
  // IHDR: width = plot 1440 + margins 114; height = plot (meridian / base circumference * 1440,
  // within [240, 1600]) + margins 108.
  EXPECT_EQ(be32(png, 16), 1554u);
  double S = 0;
  for (const Layer& L : small_slices().layers) S += L.slant_mm;
  const double plot_h =
      std::clamp(std::round(1440 * S / small_slices().layers[0].circumference_mm), 240.0, 1600.0);
  EXPECT_EQ(be32(png, 20), static_cast<std::uint32_t>(plot_h) + 108u);
  EXPECT_EQ(png, unfolded_png(small_radome(), small_slices()));
}

TEST(SlicesIo, MismatchedCloudIsAnError) {
  PointCloud other = small_radome();
  other.positions.pop_back();
  EXPECT_THROW(unfolded_png(other, small_slices()), Error);
  EXPECT_THROW(colored_by_slice(other, small_slices()), Error);
}

// ---- CLI ----------------------------------------------------------------------------------------

struct CliFixture {
  test::TempDir dir;
  std::filesystem::path in, out;
  CliFixture() : in(dir / "radome.ply"), out(dir / "out") {
    write_cloud(in, small_radome());
    std::filesystem::create_directories(out);
  }
  std::vector<std::string> outputs() const {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(out))
      names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
};

TEST(SegmentCli, WritesTheFourFiles) {
  CliFixture f;
  const auto r = test::run_cli({"segment", f.in.string(), f.out.string(), "--assume-aligned"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(f.outputs(),
            (std::vector<std::string>{".cleanpath-outputs", "align.json", "slices.csv", "slices.ply", "unfolded.png"}));
  EXPECT_EQ(test::read_bytes(f.out / "slices.csv"), slices_csv(small_slices()));
  EXPECT_NE(test::read_bytes(f.out / "align.json").find("assumed"), std::string::npos);
  EXPECT_NE(r.out.find("slices"), std::string::npos);
}

TEST(SegmentCli, AlignsFirstWithoutAssumeAligned) {
  CliFixture f;
  // A small cloud: alignment is the costly part in a Debug build.
  write_cloud(f.in, test::sample_radome({TestRadome::Kind::ellipsoid, 300, 500}, 6000, 0.2, 22));
  const auto r = test::run_cli({"segment", f.in.string(), f.out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string json = test::read_bytes(f.out / "align.json");
  EXPECT_NE(json.find("\"method\""), std::string::npos) << json;
  EXPECT_EQ(f.outputs().size(), 5u);  // (and the set's manifest)
}

TEST(SegmentCli, SetOverridesSegmentKeys) {
  CliFixture f;
  const auto r = test::run_cli({"segment", f.in.string(), f.out.string(), "--assume-aligned", "--set",
                                "segment.h_mm=50", "--set", "segment.layering=paper"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  SegmentParams p;
  p.h_mm = 50;
  p.layering = Layering::paper;
  EXPECT_EQ(test::read_bytes(f.out / "slices.csv"), slices_csv(segment(small_radome(), p)));
}

TEST(SegmentCli, SameFilesForAnyThreadCount) {
  CliFixture f;
  const auto a =
      test::run_cli({"--threads", "1", "segment", f.in.string(), (f.out / "a").string(), "--assume-aligned"});
  const auto b =
      test::run_cli({"--threads", "2", "segment", f.in.string(), (f.out / "b").string(), "--assume-aligned"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  for (const char* name : {"slices.csv", "slices.ply", "unfolded.png", "align.json"})
    EXPECT_EQ(test::read_bytes(f.out / "a" / name), test::read_bytes(f.out / "b" / name)) << name;
}

// The most radome-like real scan: an upturned wok (TSDF mesh, metres, axis +z, open rim).
TEST(SegmentCli, RealDomeScan) {
  CLEANPATH_REQUIRE_SHARED(wok, "data/snp_wok/part_scan.ply");
  test::TempDir dir;
  const auto r = test::run_cli({"segment", wok.string(), (dir / "out").string(), "--units", "m",
                                "--sample-points", "8000", "--set", "segment.min_points=20"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = lines_of(test::read_bytes(dir / "out" / "slices.csv"));
  ASSERT_GT(lines.size(), 5u);
  std::size_t total = 0;
  for (std::size_t k = 1; k < lines.size(); ++k) {
    int id, layer, sector;
    std::size_t pts = 0;
    ASSERT_EQ(std::sscanf(lines[k].c_str(), "%d,%d,%d,%zu", &id, &layer, &sector, &pts), 4);
    EXPECT_GE(pts, 20u);
    total += pts;
  }
  EXPECT_EQ(total, 8000u);
}

void expect_cli_error(const std::vector<std::string>& extra, const std::string& needle) {
  CliFixture f;
  std::vector<std::string> args{"segment", f.in.string(), f.out.string(), "--assume-aligned"};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto r = test::run_cli(args);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.err.rfind("cleanpath: error: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_TRUE(f.outputs().empty()) << "nothing may be left in the output folder";
}

TEST(SegmentCli, BadParametersExit2AndWriteNothing) {
  expect_cli_error({"--set", "segment.h_mm=0"}, "segment.h_mm");
  expect_cli_error({"--set", "segment.h_mm=-3"}, "segment.h_mm");
  expect_cli_error({"--set", "segment.theta_deg=90"}, "segment.theta_deg");
  expect_cli_error({"--set", "segment.overlap=1"}, "segment.overlap");
  expect_cli_error({"--set", "segment.overlap=-0.5"}, "segment.overlap");
  expect_cli_error({"--set", "segment.w_mm=0"}, "segment.w_mm");
  expect_cli_error({"--set", "segment.w_mm=0.001"}, "segment.w_mm");  // too many sectors
  expect_cli_error({"--set", "segment.layering=spiral"}, "segment.layering");
}

TEST(SegmentCli, EmptyScanExit2) {
  CliFixture f;
  const std::filesystem::path empty = f.dir / "empty.xyz";
  test::write_bytes(empty, "");
  const auto r = test::run_cli({"segment", empty.string(), f.out.string(), "--assume-aligned"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err.rfind("cleanpath: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("empty.xyz"), std::string::npos) << r.err;
  EXPECT_TRUE(f.outputs().empty());
}

}  // namespace
}  // namespace cleanpath
