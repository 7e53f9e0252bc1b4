// Text point files (XYZ / CSV / PTS): separators, headers, PTS, column maps, exact error lines,
// parallel chunking against a simple sequential reference parse, round trip, CLI.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/parallel.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;
namespace fs = std::filesystem;

namespace {

PointCloud read_str(const test::TempDir& dir, const std::string& name, const std::string& body,
                    const TextReadOptions& opt = {}, ReadReport* rep = nullptr) {
  const fs::path p = dir / name;
  test::write_bytes(p, body);
  return read_text(p, opt, rep);
}

/// The Error read_text throws for `body` (fails the test if none).
Error read_error(const test::TempDir& dir, const std::string& name, const std::string& body,
                 const TextReadOptions& opt = {}) {
  try {
    read_str(dir, name, body, opt);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    return e;
  }
  ADD_FAILURE() << "no error for " << name;
  return Error("none");
}

void expect_point(const PointCloud& c, std::size_t i, float x, float y, float z) {
  ASSERT_LT(i, c.size());
  EXPECT_EQ(c.positions[i].x(), x);
  EXPECT_EQ(c.positions[i].y(), y);
  EXPECT_EQ(c.positions[i].z(), z);
}

}  // namespace

TEST(TextRead, EverySeparatorGivesTheSameValues) {
  test::TempDir dir;
  for (const std::string sep : {" ", "\t", ",", ";", ", ", " \t ", "; "}) {
    const std::string body = "1.5" + sep + "-2" + sep + "3e2\n" + "+4" + sep + "5.25" + sep + "-6.125\n";
    const PointCloud c = read_str(dir, "a.xyz", body);
    ASSERT_EQ(c.size(), 2u) << "separator '" << sep << "'";
    expect_point(c, 0, 1.5f, -2.0f, 300.0f);
    expect_point(c, 1, 4.0f, 5.25f, -6.125f);
    EXPECT_FALSE(c.has_colors());
    EXPECT_FALSE(c.has_intensity());
  }
}

TEST(TextRead, SkipsBlankAndCommentLinesAndCrlf) {
  test::TempDir dir;
  ReadReport rep;
  const PointCloud c = read_str(dir, "a.xyz",
                                "# a comment\r\n\r\n// another\r\n1 2 3\r\n   \r\n  # indented\r\n4 5 6",
                                {}, &rep);
  ASSERT_EQ(c.size(), 2u);
  expect_point(c, 0, 1, 2, 3);
  expect_point(c, 1, 4, 5, 6);  // last line without a newline
  EXPECT_EQ(rep.format, "xyz");
  EXPECT_EQ(rep.points_in_file, 2u);
  EXPECT_EQ(rep.fields, (std::vector<std::string>{"x", "y", "z"}));
}

TEST(TextRead, HeaderLineNamesTheColumns) {
  test::TempDir dir;
  ReadReport rep;
  // Reordered columns, long colour names and an unknown column that is skipped.
  const PointCloud c = read_str(dir, "a.csv", "time,Z,Y,X,Red,Green,Blue,Intensity\n"
                                              "100,3,2,1,255,128,0,0.5\n"
                                              "101,6,5,4,0,1,2,7\n",
                                {}, &rep);
  ASSERT_EQ(c.size(), 2u);
  expect_point(c, 0, 1, 2, 3);
  expect_point(c, 1, 4, 5, 6);
  ASSERT_TRUE(c.has_colors());
  EXPECT_EQ(c.colors[0], (Rgb{255, 128, 0}));
  EXPECT_EQ(c.colors[1], (Rgb{0, 1, 2}));
  ASSERT_TRUE(c.has_intensity());
  EXPECT_EQ(c.intensity[0], 0.5f);
  EXPECT_EQ(c.intensity[1], 7.0f);
  EXPECT_EQ(rep.format, "csv");
  EXPECT_EQ(rep.fields, (std::vector<std::string>{"_", "z", "y", "x", "r", "g", "b", "i"}));

  // Normals by header.
  const PointCloud n = read_str(dir, "n.xyz", "x y z nx ny nz\n1 2 3 0 0 1\n");
  ASSERT_TRUE(n.has_normals());
  EXPECT_EQ(n.normals[0], Eigen::Vector3f(0, 0, 1));
}

TEST(TextRead, ByteOrderMarkOfSpreadsheetExportsIsSkipped) {
  test::TempDir dir;
  const PointCloud c = read_str(dir, "excel.csv", "\xEF\xBB\xBFX;Y;Z\r\n1;2;3\r\n");
  ASSERT_EQ(c.size(), 1u);
  expect_point(c, 0, 1, 2, 3);
}

TEST(TextRead, CommentHeaderOfOtherToolsIsUsed) {
  test::TempDir dir;
  // CloudCompare writes "//X,Y,Z,R,G,B"; 6 columns would default to x y z r g b anyway, so
  // check a case where the default would be wrong: x y z nx ny nz.
  const PointCloud c = read_str(dir, "cc.txt", "//X,Y,Z,Nx,Ny,Nz\n1,2,3,0,1,0\n");
  ASSERT_EQ(c.size(), 1u);
  ASSERT_TRUE(c.has_normals());
  EXPECT_FALSE(c.has_colors());
  EXPECT_EQ(c.normals[0], Eigen::Vector3f(0, 1, 0));
  // A comment that does not name x, y, z is just a comment.
  const PointCloud d = read_str(dir, "d.xyz", "# scanned on a tuesday with care\n1 2 3 9 8 7\n");
  ASSERT_TRUE(d.has_colors());
  EXPECT_EQ(d.colors[0], (Rgb{9, 8, 7}));
}

TEST(TextRead, HeaderWithoutXyzIsAnErrorAtItsLine) {
  test::TempDir dir;
  const Error e = read_error(dir, "h.csv", "# c\nalpha,beta,gamma\n1,2,3\n");
  EXPECT_EQ(e.location().kind, Location::Kind::line);
  EXPECT_EQ(e.location().value, 2u);
  EXPECT_NE(e.message().find("x, y and z"), std::string::npos) << e.what();
}

TEST(TextRead, DefaultColumnMaps) {
  test::TempDir dir;
  const PointCloud c4 = read_str(dir, "a.xyz", "1 2 3 0.25\n");
  ASSERT_TRUE(c4.has_intensity());
  EXPECT_FALSE(c4.has_colors());
  EXPECT_EQ(c4.intensity[0], 0.25f);

  // 0..1 colours written with a '.' are scaled by 255; integers are taken as 0..255.
  const PointCloud c6 = read_str(dir, "b.xyz", "1 2 3 1.0 0.5 0\n1 2 3 10 20 30\n");
  ASSERT_TRUE(c6.has_colors());
  EXPECT_EQ(c6.colors[0], (Rgb{255, 128, 0}));
  EXPECT_EQ(c6.colors[1], (Rgb{10, 20, 30}));
  EXPECT_FALSE(c6.has_intensity());

  const PointCloud c7 = read_str(dir, "c.xyz", "1 2 3 10 20 30 -5.5\n");
  ASSERT_TRUE(c7.has_colors());
  ASSERT_TRUE(c7.has_intensity());
  EXPECT_EQ(c7.colors[0], (Rgb{10, 20, 30}));
  EXPECT_EQ(c7.intensity[0], -5.5f);

  // Other counts: x y z, the rest ignored (and not parsed: text labels are fine there).
  const PointCloud c9 = read_str(dir, "d.xyz", "1 2 3 a b c d e f\n");
  ASSERT_EQ(c9.size(), 1u);
  expect_point(c9, 0, 1, 2, 3);
  EXPECT_FALSE(c9.has_colors());
}

TEST(TextRead, LeicaPtsCountLineAndIntensityFourth) {
  test::TempDir dir;
  ReadReport rep;
  const PointCloud c = read_str(dir, "scan.pts", "2\n1 2 3 -1200 10 20 30\n4 5 6 300 40 50 60\n", {}, &rep);
  ASSERT_EQ(c.size(), 2u);
  expect_point(c, 1, 4, 5, 6);
  ASSERT_TRUE(c.has_intensity());
  EXPECT_EQ(c.intensity[0], -1200.0f);
  EXPECT_EQ(c.intensity[1], 300.0f);
  EXPECT_EQ(c.colors[1], (Rgb{40, 50, 60}));
  EXPECT_EQ(rep.format, "pts");
  EXPECT_EQ(rep.fields, (std::vector<std::string>{"x", "y", "z", "i", "r", "g", "b"}));

  // Detected from the count line even without the .pts extension; several scan blocks.
  const PointCloud m = read_str(dir, "multi.txt", "1\n1 2 3 7 1 1 1\n2\n4 5 6 8 2 2 2\n7 8 9 9 3 3 3\n", {}, &rep);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(rep.format, "pts");
  EXPECT_EQ(m.intensity[2], 9.0f);
  EXPECT_EQ(m.colors[2], (Rgb{3, 3, 3}));
  expect_point(m, 2, 7, 8, 9);
}

TEST(TextRead, ColumnsOptionWithSkipColumns) {
  test::TempDir dir;
  TextReadOptions opt;
  opt.columns = {"_", "z", "y", "x", "_", "intensity"};
  const PointCloud c = read_str(dir, "a.csv", "id,z,y,x,label,i\n7,3,2,1,foo,0.75\n", opt);
  ASSERT_EQ(c.size(), 1u);
  expect_point(c, 0, 1, 2, 3);
  ASSERT_TRUE(c.has_intensity());
  EXPECT_EQ(c.intensity[0], 0.75f);

  // A shorter map than the line: the rest ignored. Normals by name.
  opt.columns = {"x", "y", "z", "nx", "ny", "nz"};
  const PointCloud n = read_str(dir, "b.xyz", "1 2 3 0 0 -1 99 99\n", opt);
  ASSERT_TRUE(n.has_normals());
  EXPECT_EQ(n.normals[0], Eigen::Vector3f(0, 0, -1));
}

TEST(TextRead, ColumnMapErrors) {
  test::TempDir dir;
  TextReadOptions opt;
  opt.columns = {"x", "y", "z", "temperature"};
  Error e = read_error(dir, "a.xyz", "1 2 3 4\n", opt);
  EXPECT_NE(e.message().find("unknown column name 'temperature'"), std::string::npos) << e.what();

  opt.columns = {"x", "y", "_"};
  e = read_error(dir, "b.xyz", "1 2 3\n", opt);
  EXPECT_NE(e.message().find("x, y and z"), std::string::npos) << e.what();

  opt.columns = {"x", "x", "y", "z"};
  e = read_error(dir, "c.xyz", "1 2 3 4\n", opt);
  EXPECT_NE(e.message().find("twice"), std::string::npos) << e.what();

  opt.columns = {"x", "y", "z", "r", "g"};
  e = read_error(dir, "d.xyz", "1 2 3 4 5\n", opt);
  EXPECT_NE(e.message().find("r, g, b"), std::string::npos) << e.what();

  // Too few columns for the map: reported at the first data line.
  opt.columns = {"x", "y", "z", "r", "g", "b"};
  e = read_error(dir, "e.xyz", "# c\n\n1 2 3 4\n", opt);
  EXPECT_EQ(e.location().kind, Location::Kind::line);
  EXPECT_EQ(e.location().value, 3u);
  EXPECT_NE(e.message().find("too few columns"), std::string::npos) << e.what();

  e = read_error(dir, "f.xyz", "1 2\n");
  EXPECT_EQ(e.location().value, 1u);
  EXPECT_NE(e.message().find("too few columns"), std::string::npos) << e.what();
}

TEST(TextRead, ErrorsCarryTheExactLine) {
  test::TempDir dir;
  // A bad number on line 5.
  Error e = read_error(dir, "bad.xyz", "# header comment\n1 2 3\n4 5 6\n\n7 8 x9\n10 11 12\n");
  EXPECT_EQ(e.location().kind, Location::Kind::line);
  EXPECT_EQ(e.location().value, 5u);
  EXPECT_NE(e.message().find("bad number 'x9'"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("(at line 5)"), std::string::npos) << e.what();

  e = read_error(dir, "cols.xyz", "1 2 3\n4 5 6\n7 8 9 10\n");
  EXPECT_EQ(e.location().value, 3u);
  EXPECT_NE(e.message().find("inconsistent column count"), std::string::npos) << e.what();

  e = read_error(dir, "short.xyz", "1 2 3\n4 5\n");
  EXPECT_EQ(e.location().value, 2u);

  e = read_error(dir, "colour.xyz", "1 2 3 10 20 30\n1 2 3 10 300 30\n");
  EXPECT_EQ(e.location().value, 2u);
  EXPECT_NE(e.message().find("outside 0..255"), std::string::npos) << e.what();

  e = read_error(dir, "trail.xyz", "1 2 3\n4 5 6abc\n");
  EXPECT_EQ(e.location().value, 2u);

  e = read_error(dir, "bin.xyz", std::string("\x01\x02\x00\x7f garbage", 12));
  EXPECT_EQ(e.location().kind, Location::Kind::byte);

  // One endless line: refused before tokenising it.
  std::string endless;
  while (endless.size() < (2u << 20)) endless += "1 ";
  e = read_error(dir, "endless.xyz", "# c\n" + endless);
  EXPECT_EQ(e.location().value, 2u);
}

TEST(TextRead, ErrorDeepInABigFileHasTheExactLine) {
  test::TempDir dir;
  std::string body;
  const int bad_line = 123457;  // well past the first parse chunks
  for (int i = 1; i <= 200000; ++i)
    body += i == bad_line ? "1.0 2.0 3.O\n" : std::to_string(i) + ".125 -2.5 3.75\n";
  ASSERT_GT(body.size(), 2u << 20);
  const Error e = read_error(dir, "big.xyz", body);
  EXPECT_EQ(e.location().value, static_cast<std::uint64_t>(bad_line)) << e.what();
}

TEST(TextRead, NonFiniteCoordinatesAreDroppedAndCounted) {
  test::TempDir dir;
  ReadReport rep;
  const PointCloud c = read_str(dir, "a.xyz", "1 2 3\nnan 0 0\n0 inf 0\n0 0 -infinity\n4 5 6\n1e39 0 0\n", {}, &rep);
  ASSERT_EQ(c.size(), 2u);
  expect_point(c, 1, 4, 5, 6);
  EXPECT_EQ(rep.points_in_file, 6u);
  EXPECT_EQ(rep.non_finite_dropped, 4u);  // 1e39 overflows float to inf
}

namespace {
/// A deliberately simple sequential reference parser for "x y z i" lines with comments.
PointCloud reference_parse(const std::string& body) {
  PointCloud c;
  std::istringstream in(body);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string t[4];
    ls >> t[0] >> t[1] >> t[2] >> t[3];
    const Eigen::Vector3f p(std::strtof(t[0].c_str(), nullptr), std::strtof(t[1].c_str(), nullptr),
                            std::strtof(t[2].c_str(), nullptr));
    if (!p.allFinite()) continue;
    c.positions.push_back(p);
    c.intensity.push_back(std::strtof(t[3].c_str(), nullptr));
  }
  return c;
}
}  // namespace

TEST(TextRead, ParallelChunkingEqualsASequentialReferenceParse) {
  test::TempDir dir;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-5000.0, 5000.0);
  std::string body = "# x y z i\n";
  char buf[160];
  for (int i = 0; body.size() < (6u << 20); ++i) {
    if (i % 997 == 0) body += "# a comment line in the middle\n";
    if (i % 1499 == 0) body += "\n";
    if (i % 4001 == 0) {
      body += "nan 1 2 3\n";
      continue;
    }
    const int prec = 1 + i % 9;
    std::snprintf(buf, sizeof buf, "%.*f %.*e %.*g %d\n", prec, u(rng), prec, u(rng), prec + 3, u(rng), i);
    body += buf;
  }
  const fs::path p = dir / "big.xyz";
  test::write_bytes(p, body);
  const PointCloud ref = reference_parse(body);
  ASSERT_GT(ref.size(), 100000u);

  ReadReport rep;
  set_thread_count(1);
  const PointCloud one = read_text(p, {}, &rep);
  set_thread_count(0);
  const PointCloud all = read_text(p, {}, &rep);
  ASSERT_EQ(one.size(), ref.size());
  ASSERT_EQ(all.size(), ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i) {
    ASSERT_EQ(one.positions[i], ref.positions[i]) << "point " << i;
    ASSERT_EQ(one.intensity[i], ref.intensity[i]) << "point " << i;
    ASSERT_EQ(all.positions[i], one.positions[i]) << "point " << i;
    ASSERT_EQ(all.intensity[i], one.intensity[i]) << "point " << i;
  }
  EXPECT_EQ(rep.non_finite_dropped, rep.points_in_file - ref.size());
  EXPECT_GT(rep.non_finite_dropped, 0u);
}

TEST(TextWrite, RoundTripIsExact) {
  test::TempDir dir;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1e4f, 1e4f);
  PointCloud c;
  for (int i = 0; i < 5000; ++i) {
    c.positions.emplace_back(u(rng), u(rng) * 1e-6f, u(rng) * 1e6f);
    c.normals.push_back(Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized());
    c.colors.push_back(Rgb{static_cast<std::uint8_t>(i % 256), static_cast<std::uint8_t>(i * 7 % 256),
                           static_cast<std::uint8_t>(255 - i % 256)});
    c.intensity.push_back(u(rng));
  }
  c.positions[3] = Eigen::Vector3f(0.1f, 1e-30f, -0.0f);
  for (bool full : {true, false}) {
    PointCloud w = c;
    if (!full) {
      w.normals.clear();
      w.intensity.clear();
    }
    const fs::path p = dir / "rt.xyz";
    write_text(p, w);
    ReadReport rep;
    const PointCloud r = read_text(p, {}, &rep);
    ASSERT_EQ(r.size(), w.size());
    EXPECT_EQ(r.has_normals(), w.has_normals());
    EXPECT_EQ(r.has_intensity(), w.has_intensity());
    ASSERT_TRUE(r.has_colors());
    for (std::size_t i = 0; i < w.size(); ++i) {
      ASSERT_EQ(r.positions[i], w.positions[i]) << i;
      ASSERT_EQ(r.colors[i], w.colors[i]) << i;
      if (full) {
        ASSERT_EQ(r.normals[i], w.normals[i]) << i;
        ASSERT_EQ(r.intensity[i], w.intensity[i]) << i;
      }
    }
    EXPECT_EQ(dir.entries(), std::vector<std::string>{"rt.xyz"});  // no temp file left
  }
  // An empty cloud writes a header only and reads back empty.
  write_text(dir / "empty.xyz", PointCloud{});
  EXPECT_TRUE(read_text(dir / "empty.xyz").empty());
}

TEST(TextCli, BadNumberExitsTwoWithOneLineNamingFileAndLine) {
  test::TempDir dir;
  const fs::path bad = dir / "bad.xyz";
  test::write_bytes(bad, "1 2 3\n4 5 6\n7 8 9\n10 11 12\n13 1x4 15\n");
  const auto r = test::run_cli({"info", bad.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err.rfind("cleanpath: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("bad.xyz"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(at line 5)"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;

  // convert leaves nothing behind in the output directory.
  test::TempDir out;
  const auto c = test::run_cli({"convert", bad.string(), (out / "x.xyz").string()});
  EXPECT_EQ(c.exit_code, 2);
  EXPECT_TRUE(out.entries().empty());
}

TEST(TextCli, ColumnsOptionReachesTheReader) {
  test::TempDir dir;
  const fs::path in = dir / "in.csv";
  test::write_bytes(in, "9,3,2,1\n9,6,5,4\n");
  const auto r = test::run_cli({"convert", in.string(), (dir / "out.xyz").string(), "--columns", "_,z,y,x"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const PointCloud c = read_text(dir / "out.xyz");
  ASSERT_EQ(c.size(), 2u);
  expect_point(c, 1, 4, 5, 6);
}

// ---- issue 15: decimal commas, a column named twice, control characters -------------------------

TEST(TextRead, DecimalCommasAreRefusedWithTheReason) {
  // Read as separators, "1,5;2,5;3,5" was 6 columns: x y z r g b = 1 5 2 5 3 5, silently wrong
  // (or a puzzling "colour value" error when a fraction exceeded 255).
  test::TempDir dir;
  Error e = read_error(dir, "semi.csv", "x;y;z\n1,5;2,5;3,5\n4,25;5,5;6,75\n");
  EXPECT_NE(e.message().find("decimal commas are not supported (line 2: '1,5'); export with a decimal point"),
            std::string::npos)
      << e.what();
  e = read_error(dir, "space.xyz", "# scan\n1,5 2,5 3,5\n");
  EXPECT_NE(e.message().find("decimal commas are not supported (line 2: '1,5')"), std::string::npos) << e.what();
  e = read_error(dir, "tabs.txt", "12,5\t13,5\t300,5\n");
  EXPECT_NE(e.message().find("(line 1: '12,5')"), std::string::npos) << e.what();
  // Only one coordinate with a fraction: still found.
  e = read_error(dir, "one.csv", "1;2,5;3\n");
  EXPECT_NE(e.message().find("(line 1: '2,5')"), std::string::npos) << e.what();
  // Integers first, a decimal comma further down: the failing line says why.
  e = read_error(dir, "later.csv", "1;2;3\n4;5;6\n7,5;8;9\n");
  EXPECT_NE(e.message().find("decimal commas are not supported (line 3: '7,5')"), std::string::npos) << e.what();

  // Comma-separated files are not decimal-comma files.
  for (const char* body : {"1,2,3\n4,5,6\n", "1, 2, 3\n4, 5, 6\n", "1.5,2.5,3.5\n", "x,y,z\n1,2,3\n"}) {
    SCOPED_TRACE(body);
    const PointCloud c = read_str(dir, "ok.csv", body);
    ASSERT_GE(c.size(), 1u);
    EXPECT_EQ(c.positions[0].z(), c.positions[0].x() + 2.0f);
  }
}

TEST(TextRead, ColumnListOrHeaderNamingAColumnTwiceIsAnError) {
  test::TempDir dir;
  TextReadOptions opt;
  opt.columns = {"x", "y", "z", "x"};
  Error e = read_error(dir, "cols.xyz", "1 2 3 4\n", opt);
  EXPECT_NE(e.message().find("column 'x' appears twice in the column list"), std::string::npos) << e.what();
  e = read_error(dir, "head.csv", "x,y,z,x\n1,2,3,4\n");
  EXPECT_NE(e.message().find("column 'x' appears twice in the header line"), std::string::npos) << e.what();
}

TEST(TextRead, ControlCharactersFromTheFileAreEscaped) {
  test::TempDir dir;
  Error e = read_error(dir, "esc.xyz", "1 2 3\n4 \x1b[2J\x1b[31mfive 6\n");
  const std::string what = e.what();
  EXPECT_NE(what.find("bad number '\\x1b[2J\\x1b[31mfive' in column 2"), std::string::npos) << what;
  EXPECT_EQ(what.find('\x1b'), std::string::npos) << what;
  e = read_error(dir, "nul.xyz", "1 2 3\n4 5" + std::string(1, '\0') + " 6\n");
  EXPECT_NE(std::string(e.what()).find("bad number '5\\x00' in column 2 (y) (at line 2)"), std::string::npos)
      << e.what();
}
