// PCD reader and writer: bit-exact round trips of every encoding, crafted headers of every version
// and field kind, the real PCL / Open3D files with their known counts, every bad-input case (the
// message names the file, the problem and the line or byte), and the CLI.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/parallel.hpp"
#include "cloud/lzf.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;
namespace fs = std::filesystem;
using cleanpath::test::read_bytes;
using cleanpath::test::run_cli;
using cleanpath::test::TempDir;
using cleanpath::test::write_bytes;

namespace {

// ---- helpers -----------------------------------------------------------------------------------

struct Bytes {
  std::string s;
  template <class T>
  Bytes& put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    s.append(b, sizeof(T));
    return *this;
  }
};

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
bool same_bits(float a, float b) { return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b); }

std::string header(const std::string& fields, const std::string& size, const std::string& type,
                   const std::string& count, std::uint64_t width, std::uint64_t height, const std::string& data,
                   const std::string& version = "0.7") {
  std::string h = "# .PCD v" + version + " - Point Cloud Data file format\nVERSION " + version + "\nFIELDS " +
                  fields + "\nSIZE " + size + "\nTYPE " + type + "\n";
  if (!count.empty()) h += "COUNT " + count + "\n";
  h += "WIDTH " + std::to_string(width) + "\nHEIGHT " + std::to_string(height) + "\n";
  if (version == "0.7") h += "VIEWPOINT 0 0 0 1 0 0 0\n";
  h += "POINTS " + std::to_string(width * height) + "\nDATA " + data + "\n";
  return h;
}

/// A literal-only LZF stream (independent of our compressor).
std::string literal_lzf(const std::string& raw) {
  std::string out;
  for (std::size_t at = 0; at < raw.size(); at += 32) {
    const std::size_t n = std::min<std::size_t>(32, raw.size() - at);
    out += static_cast<char>(n - 1);
    out += raw.substr(at, n);
  }
  return out;
}

std::string compressed_body(const std::string& lzf_data, std::uint32_t uncompressed) {
  Bytes b;
  b.put(static_cast<std::uint32_t>(lzf_data.size())).put(uncompressed);
  return b.s + lzf_data;
}

struct Caught {
  bool thrown = false;
  std::string what, file, message;
  Location where;
};

Caught read_error(const fs::path& p) {
  Caught c;
  try {
    read_pcd(p);
  } catch (const Error& e) {
    c.thrown = true;
    c.what = e.what();
    c.file = e.file();
    c.message = e.message();
    c.where = e.location();
  }
  return c;
}

/// Reading `bytes` fails with a message containing `part`, naming the file, at the given place.
void expect_bad(const std::string& bytes, const std::string& part, Location::Kind kind, std::uint64_t at) {
  TempDir d;
  const fs::path p = d / "bad.pcd";
  write_bytes(p, bytes);
  const Caught c = read_error(p);
  ASSERT_TRUE(c.thrown) << "no error; expected: " << part;
  EXPECT_EQ(c.file, p.string());
  EXPECT_TRUE(contains(c.message, part)) << c.what << "\n  expected: " << part;
  EXPECT_EQ(c.where.kind, kind) << c.what;
  if (kind != Location::Kind::none) { EXPECT_EQ(c.where.value, at) << c.what; }
}

PointCloud full_cloud(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1000.0f, 1000.0f);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.positions.emplace_back(u(rng), u(rng), u(rng) * 1e-3f);
    c.normals.emplace_back(Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized());
    c.colors.push_back({static_cast<std::uint8_t>(rng()), static_cast<std::uint8_t>(rng()),
                        static_cast<std::uint8_t>(rng())});
    c.intensity.push_back(u(rng));
  }
  // Floats that are hard to print: tiny, huge, denormal, negative zero, 1/3, integer-valued.
  const float hard[] = {1e-30f, 3.4e38f, std::numeric_limits<float>::denorm_min(), -0.0f, 1.0f / 3.0f, 16777216.0f};
  for (std::size_t k = 0; k < std::size(hard) && k < n; ++k) {
    c.positions[k] = Eigen::Vector3f(hard[k], -hard[k], hard[(k + 1) % std::size(hard)]);
    c.intensity[k] = hard[k];
  }
  if (n > 0) c.colors[0] = {255, 255, 255};
  return c;
}

void expect_same_cloud(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.normals.size(), b.normals.size());
  ASSERT_EQ(a.colors.size(), b.colors.size());
  ASSERT_EQ(a.intensity.size(), b.intensity.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(same_bits(a.positions[i][k], b.positions[i][k])) << "point " << i << " axis " << k;
      if (a.has_normals()) { ASSERT_TRUE(same_bits(a.normals[i][k], b.normals[i][k])) << "normal " << i; }
    }
    if (a.has_colors()) { ASSERT_EQ(a.colors[i], b.colors[i]) << "colour " << i; }
    if (a.has_intensity()) { ASSERT_TRUE(same_bits(a.intensity[i], b.intensity[i])) << "intensity " << i; }
  }
}

// ---- round trips -------------------------------------------------------------------------------

TEST(Pcd, RoundTripEveryEncodingBitExact) {
  TempDir d;
  const PointCloud all = full_cloud(150'000, 1);  // > 2 chunks of the parallel decoder
  PointCloud xyz;
  xyz.positions = all.positions;
  PointCloud xyz_rgb = xyz;
  xyz_rgb.colors = all.colors;
  PointCloud xyz_i = xyz;
  xyz_i.intensity = all.intensity;
  const PointCloud* clouds[] = {&all, &xyz, &xyz_rgb, &xyz_i};
  for (const PointCloud* c : clouds) {
    for (Encoding e : {Encoding::ascii, Encoding::binary, Encoding::binary_compressed}) {
      const fs::path p = d / "rt.pcd";
      write_pcd(p, *c, e);
      ReadReport rep;
      const PointCloud back = read_pcd(p, &rep);
      expect_same_cloud(*c, back);
      EXPECT_EQ(rep.points_in_file, c->size());
      EXPECT_EQ(rep.non_finite_dropped, 0u);
      EXPECT_EQ(rep.width, c->size());
      EXPECT_EQ(rep.height, 1u);
    }
  }
  EXPECT_EQ(d.entries(), std::vector<std::string>{"rt.pcd"});  // no temporary files left
}

TEST(Pcd, RoundTripEmptyAndSinglePoint) {
  TempDir d;
  PointCloud empty;
  PointCloud one = full_cloud(1, 5);
  for (Encoding e : {Encoding::ascii, Encoding::binary, Encoding::binary_compressed}) {
    write_pcd(d / "e.pcd", empty, e);
    EXPECT_EQ(read_pcd(d / "e.pcd").size(), 0u);
    write_pcd(d / "o.pcd", one, e);
    expect_same_cloud(one, read_pcd(d / "o.pcd"));
  }
}

TEST(Pcd, WriterHeaderIsPclV07) {
  TempDir d;
  const PointCloud c = full_cloud(3, 2);
  write_pcd(d / "c.pcd", c, Encoding::binary_compressed);
  const std::string s = read_bytes(d / "c.pcd");
  const std::string expect =
      "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
      "FIELDS x y z normal_x normal_y normal_z rgb intensity\nSIZE 4 4 4 4 4 4 4 4\nTYPE F F F F F F F F\n"
      "COUNT 1 1 1 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA binary_compressed\n";
  ASSERT_EQ(s.substr(0, expect.size()), expect);
  // The compressed block holds one field after another (x of all points first).
  std::uint32_t sizes[2];
  std::memcpy(sizes, s.data() + expect.size(), 8);
  EXPECT_EQ(sizes[1], 3u * 8u * 4u);
  std::vector<std::uint8_t> raw(sizes[1]);
  const auto* packed = reinterpret_cast<const std::uint8_t*>(s.data() + expect.size() + 8);
  ASSERT_TRUE(lzf::decompress({packed, sizes[0]}, raw).ok);
  float v;
  std::memcpy(&v, raw.data() + 4, 4);  // second value of the x block
  EXPECT_TRUE(same_bits(v, c.positions[1].x()));
  std::uint32_t rgb;
  std::memcpy(&rgb, raw.data() + 6 * 3 * 4 + 2 * 4, 4);  // rgb block, third point
  EXPECT_EQ(rgb, (std::uint32_t{c.colors[2].r} << 16) | (std::uint32_t{c.colors[2].g} << 8) | c.colors[2].b);

  // ascii: rgb declared U and written as the packed integer (PCL's convention).
  PointCloud one;
  one.positions = {Eigen::Vector3f(1.5f, -2.0f, 0.1f)};
  one.colors = {{1, 2, 3}};
  write_pcd(d / "a.pcd", one, Encoding::ascii);
  const std::string a = read_bytes(d / "a.pcd");
  EXPECT_TRUE(contains(a, "FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\n")) << a;
  EXPECT_TRUE(contains(a, "DATA ascii\n1.5 -2 0.1 66051\n")) << a;
}

TEST(Pcd, WriterRejectsBigEndianAndLeavesNothing) {
  TempDir d;
  try {
    write_pcd(d / "x.pcd", full_cloud(3, 1), Encoding::binary_big_endian);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), (d / "x.pcd").string());
    EXPECT_TRUE(contains(e.message(), "big-endian")) << e.what();
  }
  EXPECT_TRUE(d.entries().empty());
}

TEST(Pcd, ParallelWriteIsThreadCountIndependent) {
  TempDir d;
  const PointCloud c = full_cloud(200'000, 3);
  for (Encoding e : {Encoding::ascii, Encoding::binary, Encoding::binary_compressed}) {
    set_thread_count(1);
    write_pcd(d / "1.pcd", c, e);
    set_thread_count(2);
    write_pcd(d / "2.pcd", c, e);
    set_thread_count(0);
    EXPECT_EQ(read_bytes(d / "1.pcd"), read_bytes(d / "2.pcd"));
  }
}

TEST(Pcd, NonFinitePointsAreDroppedAndCounted) {
  TempDir d;
  PointCloud c = full_cloud(1000, 4);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  std::vector<std::uint8_t> keep(c.size(), 1);
  for (std::size_t i = 0; i < c.size(); i += 7) {
    c.positions[i][static_cast<int>(i % 3)] = (i % 2) ? nan : -inf;
    keep[i] = 0;
  }
  PointCloud expect = c;
  expect.filter(keep);
  for (Encoding e : {Encoding::ascii, Encoding::binary, Encoding::binary_compressed}) {
    write_pcd(d / "n.pcd", c, e);
    ReadReport rep;
    const PointCloud back = read_pcd(d / "n.pcd", &rep);
    EXPECT_EQ(rep.points_in_file, 1000u);
    EXPECT_EQ(rep.non_finite_dropped, 143u);  // 0, 7, ..., 994
    expect_same_cloud(expect, back);
  }
}

// ---- crafted headers ---------------------------------------------------------------------------

TEST(Pcd, ReadsV05AsciiWithoutViewpointOrCount) {
  TempDir d;
  write_bytes(d / "a.pcd",
              "# .PCD v.5 - Point Cloud Data file format\nVERSION .5\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
              "WIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n0.0054216 0.11349 0.040749\n"
              "-1 +2 3e-2\n\n  nan 1 1 \n");
  ReadReport rep;
  const PointCloud c = read_pcd(d / "a.pcd", &rep);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.positions[0], Eigen::Vector3f(0.0054216f, 0.11349f, 0.040749f));
  EXPECT_EQ(c.positions[1], Eigen::Vector3f(-1.0f, 2.0f, 0.03f));
  EXPECT_EQ(rep.format, "pcd ascii");
  EXPECT_EQ(rep.fields, (std::vector<std::string>{"x", "y", "z"}));
  EXPECT_EQ(rep.points_in_file, 3u);
  EXPECT_EQ(rep.non_finite_dropped, 1u);
}

TEST(Pcd, ReadsOldHeadersWithOnlyPointsOrOnlyWidth) {
  TempDir d;
  write_bytes(d / "p.pcd", "VERSION .5\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n");
  ReadReport rep;
  EXPECT_EQ(read_pcd(d / "p.pcd", &rep).size(), 2u);
  EXPECT_EQ(rep.width, 2u);
  EXPECT_EQ(rep.height, 1u);
  write_bytes(d / "w.pcd", "VERSION .6\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA ascii\r\n1 2 3\r\n4 5 6\r\n");
  EXPECT_EQ(read_pcd(d / "w.pcd", &rep).size(), 2u);
  EXPECT_EQ(rep.points_in_file, 2u);
}

TEST(Pcd, ReadsV06BinaryWithCountArraysAndSkippedTypes) {
  // x F8, y F4, z I2 (integers), a 3-float array, a U1 label, an I2 flag, intensity U2.
  TempDir d;
  const std::string h = header("x y z fpfh label flag intensity", "8 4 2 4 1 2 2", "F F I F U I U",
                               "1 1 1 3 1 1 1", 2, 1, "binary", "0.6");
  EXPECT_FALSE(contains(h, "VIEWPOINT"));
  Bytes b;
  b.put(1.25).put(-2.5f).put<std::int16_t>(-7).put(9.f).put(9.f).put(9.f).put<std::uint8_t>(200).put<std::int16_t>(-1).put<std::uint16_t>(60000);
  b.put(1e300).put(0.5f).put<std::int16_t>(3).put(9.f).put(9.f).put(9.f).put<std::uint8_t>(1).put<std::int16_t>(2).put<std::uint16_t>(7);
  write_bytes(d / "b.pcd", h + b.s);
  ReadReport rep;
  const PointCloud c = read_pcd(d / "b.pcd", &rep);
  ASSERT_EQ(c.size(), 1u);  // 1e300 overflows float: non-finite, dropped
  EXPECT_EQ(rep.non_finite_dropped, 1u);
  EXPECT_EQ(c.positions[0], Eigen::Vector3f(1.25f, -2.5f, -7.0f));
  ASSERT_TRUE(c.has_intensity());
  EXPECT_EQ(c.intensity[0], 60000.0f);
  EXPECT_FALSE(c.has_normals());
  EXPECT_FALSE(c.has_colors());
  EXPECT_EQ(rep.fields, (std::vector<std::string>{"x", "y", "z", "fpfh", "label", "flag", "intensity"}));
  EXPECT_EQ(rep.format, "pcd binary");

  // The same in ascii (array values on the line) and binary_compressed (one block per field).
  write_bytes(d / "a.pcd", header("x y z fpfh label flag intensity", "8 4 2 4 1 2 2", "F F I F U I U",
                                  "1 1 1 3 1 1 1", 1, 1, "ascii") + "1.25 -2.5 -7 9 9 9 200 -1 60000\n");
  const PointCloud a = read_pcd(d / "a.pcd");
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a.positions[0], c.positions[0]);
  EXPECT_EQ(a.intensity[0], 60000.0f);

  Bytes soa;  // two points, fields one after another
  soa.put(1.25).put(2.0).put(-2.5f).put(0.5f).put<std::int16_t>(-7).put<std::int16_t>(3);
  for (int i = 0; i < 6; ++i) soa.put(9.f);
  soa.put<std::uint8_t>(1).put<std::uint8_t>(2).put<std::int16_t>(0).put<std::int16_t>(0).put<std::uint16_t>(11).put<std::uint16_t>(12);
  ASSERT_EQ(soa.s.size(), 2u * 31u);
  write_bytes(d / "c.pcd", header("x y z fpfh label flag intensity", "8 4 2 4 1 2 2", "F F I F U I U",
                                  "1 1 1 3 1 1 1", 2, 1, "binary_compressed") +
                               compressed_body(literal_lzf(soa.s), 62));
  const PointCloud z = read_pcd(d / "c.pcd", &rep);
  ASSERT_EQ(z.size(), 2u);
  EXPECT_EQ(z.positions[1], Eigen::Vector3f(2.0f, 0.5f, 3.0f));
  EXPECT_EQ(z.intensity[0], 11.0f);
  EXPECT_EQ(z.intensity[1], 12.0f);
  EXPECT_EQ(rep.format, "pcd binary_compressed");
}

TEST(Pcd, ReadsRgbaU4AndPackedFloatRgb) {
  TempDir d;
  Bytes b;
  b.put(1.f).put(2.f).put(3.f).put<std::uint32_t>(0x80112233u);  // alpha 0x80 ignored
  write_bytes(d / "u.pcd", header("x y z rgba", "4 4 4 4", "F F F U", "1 1 1 1", 1, 1, "binary") + b.s);
  PointCloud c = read_pcd(d / "u.pcd");
  ASSERT_TRUE(c.has_colors());
  EXPECT_EQ(c.colors[0], (Rgb{0x11, 0x22, 0x33}));

  Bytes f;  // PCL PointXYZRGB: float whose bits are 0xFFRRGGBB (a NaN pattern: must not matter)
  f.put(1.f).put(2.f).put(3.f).put(std::bit_cast<float>(0xFFA0B0C0u));
  write_bytes(d / "f.pcd", header("x y z rgb", "4 4 4 4", "F F F F", "", 1, 1, "binary") + f.s);
  c = read_pcd(d / "f.pcd");
  EXPECT_EQ(c.colors[0], (Rgb{0xA0, 0xB0, 0xC0}));

  // ascii: integer token = packed value; float token = the float whose bits are the value.
  const float packed = std::bit_cast<float>(0x00010203u);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(packed));
  write_bytes(d / "a.pcd", header("x y z rgb", "4 4 4 4", "F F F F", "1 1 1 1", 2, 1, "ascii") +
                               "0 0 0 16711935\n0 0 0 " + buf + "\n");
  c = read_pcd(d / "a.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.colors[0], (Rgb{255, 0, 255}));
  EXPECT_EQ(c.colors[1], (Rgb{1, 2, 3}));
}

TEST(Pcd, ReadsNormalsOnlyWhenAllThreeArePresent) {
  TempDir d;
  Bytes b;
  b.put(1.f).put(2.f).put(3.f).put(0.f).put(0.f).put(1.f).put(0.25f);
  write_bytes(d / "n.pcd", header("x y z normal_x normal_y normal_z curvature", "4 4 4 4 4 4 4", "F F F F F F F",
                                  "1 1 1 1 1 1 1", 1, 1, "binary") + b.s);
  PointCloud c = read_pcd(d / "n.pcd");
  ASSERT_TRUE(c.has_normals());
  EXPECT_EQ(c.normals[0], Eigen::Vector3f(0, 0, 1));
  Bytes p;
  p.put(1.f).put(2.f).put(3.f).put(0.f).put(0.f);
  write_bytes(d / "p.pcd", header("x y z normal_x normal_y", "4 4 4 4 4", "F F F F F", "", 1, 1, "binary") + p.s);
  c = read_pcd(d / "p.pcd");
  EXPECT_FALSE(c.has_normals());
  EXPECT_EQ(c.positions[0], Eigen::Vector3f(1, 2, 3));
}

TEST(Pcd, PaddingFieldsAreSkippedAndNotStoredInCompressedBlocks) {
  TempDir d;
  // PCL pads PointXYZ to 16 bytes with a "_" field; it is in binary records, not compressed blocks.
  Bytes b;
  b.put(1.f).put(2.f).put(3.f).put(0xDEADBEEFu).put(4.f).put(5.f).put(6.f).put(0xDEADBEEFu);
  write_bytes(d / "b.pcd", header("x y z _", "4 4 4 4", "F F F U", "1 1 1 1", 2, 1, "binary") + b.s);
  PointCloud c = read_pcd(d / "b.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.positions[1], Eigen::Vector3f(4, 5, 6));
  Bytes soa;
  soa.put(1.f).put(4.f).put(2.f).put(5.f).put(3.f).put(6.f);
  write_bytes(d / "c.pcd", header("x y z _", "4 4 4 4", "F F F U", "1 1 1 1", 2, 1, "binary_compressed") +
                               compressed_body(literal_lzf(soa.s), 24));
  c = read_pcd(d / "c.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.positions[0], Eigen::Vector3f(1, 2, 3));
  EXPECT_EQ(c.positions[1], Eigen::Vector3f(4, 5, 6));
}

TEST(Pcd, TrailingPaddingAfterBinaryDataIsAccepted) {
  // PCL pads binary files with zeros up to a page boundary; the records end where POINTS says.
  TempDir d;
  Bytes b;
  b.put(1.f).put(2.f).put(3.f);
  write_bytes(d / "p.pcd", header("x y z", "4 4 4", "F F F", "1 1 1", 1, 1, "binary") + b.s + std::string(4000, '\0'));
  const PointCloud c = read_pcd(d / "p.pcd");
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.positions[0], Eigen::Vector3f(1, 2, 3));
}

TEST(Pcd, OrganizedCloudReportsWidthAndHeight) {
  TempDir d;
  Bytes b;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < 6; ++i) b.put(i % 2 ? nan : float(i)).put(1.f).put(2.f);
  write_bytes(d / "o.pcd", header("x y z", "4 4 4", "F F F", "1 1 1", 3, 2, "binary") + b.s);
  ReadReport rep;
  const PointCloud c = read_pcd(d / "o.pcd", &rep);
  EXPECT_EQ(c.size(), 3u);
  EXPECT_EQ(rep.width, 3u);
  EXPECT_EQ(rep.height, 2u);
  EXPECT_EQ(rep.points_in_file, 6u);
  EXPECT_EQ(rep.non_finite_dropped, 3u);
  EXPECT_EQ(c.positions[2], Eigen::Vector3f(4, 1, 2));
}

// ---- real files --------------------------------------------------------------------------------

TEST(PcdShared, BunnyAsciiV5) {
  CLEANPATH_REQUIRE_SHARED(p, "data/pcl/bunny.pcd");
  ReadReport rep;
  const PointCloud c = read_pcd(p, &rep);
  EXPECT_EQ(c.size(), 397u);
  EXPECT_EQ(rep.points_in_file, 397u);
  EXPECT_EQ(rep.format, "pcd ascii");
  EXPECT_EQ(c.positions[0], Eigen::Vector3f(0.0054216f, 0.11349f, 0.040749f));  // first data line
  const Aabb box = bounding_box(c);
  EXPECT_LT(box.extent().maxCoeff(), 0.2f);  // the Stanford bunny, in metres
}

void expect_organized_rgbd(const fs::path& p, std::uint64_t nan_points) {
  ReadReport rep;
  const PointCloud c = read_pcd(p, &rep);
  EXPECT_EQ(rep.format, "pcd binary_compressed");
  EXPECT_EQ(rep.fields, (std::vector<std::string>{"x", "y", "z", "rgba"}));
  EXPECT_EQ(rep.width, 640u);
  EXPECT_EQ(rep.height, 480u);
  EXPECT_EQ(rep.points_in_file, 307'200u);
  EXPECT_EQ(rep.non_finite_dropped, nan_points);
  EXPECT_EQ(c.size(), 307'200u - nan_points);
  EXPECT_TRUE(c.has_colors());
  // Depth-camera points lie in front of the camera, within a few metres.
  const Aabb box = bounding_box(c);
  EXPECT_GT(box.min.z(), 0.3f);
  EXPECT_LT(box.max.z(), 4.0f);
  std::size_t grey = 0;
  for (const Rgb& k : c.colors) grey += (k.r == k.g && k.g == k.b) ? 1 : 0;
  EXPECT_LT(grey, c.size() / 2);  // real colour, not a mis-read alpha or zeros
}

TEST(PcdShared, MilkCartonBinaryCompressedOrganized) {
  CLEANPATH_REQUIRE_SHARED(p, "data/pcl/milk_cartoon_all_small_clorox.pcd");
  expect_organized_rgbd(p, 65'793);
}

TEST(PcdShared, TableSceneBinaryCompressedOrganized) {
  CLEANPATH_REQUIRE_SHARED(p, "data/pcl/table_scene_mug_stereo_textured.pcd");
  expect_organized_rgbd(p, 97'920);
}

TEST(PcdShared, Open3dFragmentBinaryWithNormalsAndRgb) {
  CLEANPATH_REQUIRE_SHARED(p, "data/open3d/fragment.pcd");
  ReadReport rep;
  const PointCloud c = read_pcd(p, &rep);
  EXPECT_EQ(c.size(), 113'662u);
  EXPECT_EQ(rep.format, "pcd binary");
  ASSERT_TRUE(c.has_normals());
  ASSERT_TRUE(c.has_colors());
  for (const Eigen::Vector3f& n : c.normals) ASSERT_NEAR(n.norm(), 1.0f, 1e-3f);
  // The first record, straight from the file bytes: x y z rgb normal_x ... (8 floats).
  const std::string s = read_bytes(p);
  const std::size_t at = s.find("DATA binary\n") + 12;
  float rec[8];
  std::memcpy(rec, s.data() + at, sizeof rec);
  EXPECT_TRUE(same_bits(c.positions[0].x(), rec[0]));
  EXPECT_TRUE(same_bits(c.positions[0].z(), rec[2]));
  EXPECT_TRUE(same_bits(c.normals[0].y(), rec[5]));
  const std::uint32_t rgb = std::bit_cast<std::uint32_t>(rec[3]);
  EXPECT_EQ(c.colors[0], (Rgb{static_cast<std::uint8_t>(rgb >> 16), static_cast<std::uint8_t>(rgb >> 8),
                              static_cast<std::uint8_t>(rgb)}));
  // Re-written compressed and read back: the same cloud.
  TempDir d;
  write_pcd(d / "f.pcd", c, Encoding::binary_compressed);
  expect_same_cloud(c, read_pcd(d / "f.pcd"));
}

// ---- bad input ---------------------------------------------------------------------------------

using K = Location::Kind;

TEST(PcdBad, HeaderProblemsNameTheLine) {
  const std::string v = "VERSION 0.7\n";
  expect_bad("", "empty file", K::none, 0);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\n", "without a DATA line", K::line, 6);
  expect_bad("# c\n" + v + "FIELDS x y z\nGARBAGE here\n", "not a PCD header line: 'GARBAGE here'", K::line, 4);
  expect_bad("\x89PNG\r\n\x1a\n", "not a PCD header line", K::line, 1);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n", "SIZE has 2 values but FIELDS has 3",
             K::line, 3);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n", "TYPE has 4 values", K::line, 4);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nDATA ascii\n", "COUNT has 2 values",
             K::line, 5);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nDATA ascii\n", "SIZE '3' of field 'z'", K::line, 3);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F D\nWIDTH 1\nDATA ascii\n", "TYPE 'D' of field 'z'", K::line, 4);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nWIDTH 1\nDATA ascii\n", "TYPE F with SIZE 2", K::line, 4);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 0\nWIDTH 1\nDATA ascii\n", "COUNT '0' of field 'z'",
             K::line, 5);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH abc\nDATA ascii\n", "WIDTH 'abc'", K::line, 5);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 5000000000\nDATA ascii\n", "below 2^32", K::line, 5);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 3\nPOINTS 5\nDATA ascii\n",
             "POINTS 5 is not WIDTH x HEIGHT = 2 x 3 = 6", K::line, 7);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA binary_lzma\n", "unknown DATA kind 'binary_lzma'",
             K::line, 6);
  expect_bad(v + "FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nDATA ascii\n1 2\n", "no x, y and z", K::line, 2);
  expect_bad(v + "FIELDS x y z\nFIELDS x y z\n", "duplicate FIELDS line (first at line 2)", K::line, 3);
  expect_bad("VERSION 0.9\n", "unsupported VERSION '0.9'", K::line, 1);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 3 1 1\nWIDTH 1\nDATA ascii\n", "field 'x' has COUNT 3",
             K::line, 2);
  expect_bad(v + "FIELDS x y z rgb\nSIZE 4 4 4 2\nTYPE F F F U\nWIDTH 1\nDATA ascii\n", "a packed colour is 4 bytes",
             K::line, 4);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nVIEWPOINT 0 0 0\nDATA ascii\n", "VIEWPOINT needs 7",
             K::line, 6);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nHEIGHT 1\nDATA ascii\n", "HEIGHT but no WIDTH", K::line, 5);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nDATA ascii\n", "neither WIDTH/HEIGHT nor POINTS", K::line, 5);
  expect_bad(v + "SIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n", "no FIELDS line", K::line, 5);
  expect_bad(v + "FIELDS x y z\nTYPE F F F\nWIDTH 1\nDATA ascii\n", "no SIZE line", K::line, 5);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nWIDTH 1\nDATA ascii\n", "no TYPE line", K::line, 5);
  expect_bad(v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS -1\nDATA ascii\n", "POINTS '-1'", K::line, 6);
}

TEST(PcdBad, AsciiDataProblemsNameTheLine) {
  const std::string h = header("x y z", "4 4 4", "F F F", "1 1 1", 2, 1, "ascii");  // 11 lines
  expect_bad(h + "1.0 2.0 3.0\n4.0 5.0\n", "line has 2 values; expected 3", K::line, 13);
  expect_bad(h + "1 2 3\n4 five 6\n", "'five' is not a number (field y)", K::line, 13);
  expect_bad(h + "1.000 2.000 3.000\n", "ascii data ends after 1 of POINTS 2", K::line, 13);
  expect_bad(h + "1 2 3\n4 5 6\n7 8 9\n", "more data lines than POINTS 2", K::line, 14);
  expect_bad(header("x y z rgb", "4 4 4 4", "F F F U", "", 1, 1, "ascii") + "1 2 3 red\n", "not a packed colour",
             K::line, 11);
}

TEST(PcdBad, BinaryTruncationNamesTheByte) {
  const std::string h = header("x y z", "4 4 4", "F F F", "1 1 1", 3, 1, "binary");
  expect_bad(h + std::string(30, '\0'), "binary data truncated", K::byte, h.size() + 24);
  expect_bad(h, "binary data truncated", K::byte, h.size());
}

TEST(PcdBad, HugeClaimsFailBeforeAllocating) {
  // A tiny file claiming 10^12 points (WIDTH x HEIGHT) must fail at once, in every encoding.
  for (const char* data : {"ascii", "binary", "binary_compressed"}) {
    const std::string h = header("x y z", "4 4 4", "F F F", "1 1 1", 1'000'000, 1'000'000, data);
    const auto t0 = std::chrono::steady_clock::now();
    TempDir d;
    write_bytes(d / "h.pcd", h + std::string(1000, '1'));
    const Caught c = read_error(d / "h.pcd");
    EXPECT_TRUE(c.thrown) << data;
    EXPECT_EQ(c.file, (d / "h.pcd").string());
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2)) << data;
  }
  const std::string ha = header("x y z", "4 4 4", "F F F", "1 1 1", 1'000'000, 1'000'000, "ascii");
  expect_bad(ha + "1 2 3\n", "cannot fit in the 6 bytes of ascii data", K::line, 12);
  // COUNT so large a record overflows nothing but cannot fit the file.
  expect_bad(header("x y z big", "4 4 4 8", "F F F F", "1 1 1 2147483648", 2, 1, "binary"), "binary data truncated",
             K::byte, header("x y z big", "4 4 4 8", "F F F F", "1 1 1 2147483648", 2, 1, "binary").size());
}

TEST(PcdBad, CompressedProblemsNameTheByte) {
  const std::string h = header("x y z", "4 4 4", "F F F", "1 1 1", 2, 1, "binary_compressed");
  const std::size_t n = h.size();
  Bytes raw;
  raw.put(1.f).put(2.f).put(3.f).put(4.f).put(5.f).put(6.f);
  const std::string good = literal_lzf(raw.s);
  {  // sanity: the well-formed file reads
    TempDir d;
    write_bytes(d / "ok.pcd", h + compressed_body(good, 24));
    EXPECT_EQ(read_pcd(d / "ok.pcd").positions[1], Eigen::Vector3f(2, 4, 6));
  }
  expect_bad(h + "\x05\0\0", "need 8 for the two sizes", K::byte, n);
  Bytes big;
  big.put<std::uint32_t>(1000).put<std::uint32_t>(24);
  expect_bad(h + big.s + good, "compressed size 1000 exceeds the 25 bytes left", K::byte, n);
  expect_bad(h + compressed_body(good, 28), "uncompressed size 28 is not POINTS x bytes per point = 2 x 12", K::byte,
             n + 4);
  // 10^6 points need 12 MB uncompressed: impossible from 25 compressed bytes.
  const std::string hm = header("x y z", "4 4 4", "F F F", "1 1 1", 1'000'000, 1, "binary_compressed");
  expect_bad(hm + compressed_body(good, 12'000'000), "impossible from 25 compressed bytes", K::byte, hm.size() + 4);
  // Corrupt streams: a reference before the start, an overrun, a stream too short.
  std::string before = good;
  before[0] = static_cast<char>(1 << 5);  // first item becomes a back-reference
  expect_bad(h + compressed_body(before, 24), "corrupt LZF data: back-reference before the start", K::byte, n + 8);
  std::string overrun = good + std::string("\x00\x07", 2);  // one more literal byte than fits
  expect_bad(h + compressed_body(overrun, 24), "corrupt LZF data: output overrun", K::byte, n + 8 + good.size());
  std::string cut = good.substr(0, 20);
  expect_bad(h + compressed_body(cut, 24), "corrupt LZF data: literal run truncated", K::byte, n + 8);
  std::string shortish = literal_lzf(raw.s.substr(0, 20));
  expect_bad(h + compressed_body(shortish, 24), "LZF data decodes to 20 bytes but the header says 24", K::byte,
             n + 8 + shortish.size());
}

// ---- CLI ---------------------------------------------------------------------------------------

TEST(PcdCli, InfoOnBadFileIsOneErrorLineAndExit2) {
  TempDir d;
  const fs::path bad = d / "bad.pcd";
  write_bytes(bad, header("x y z", "4 4 4", "F F F", "1 1 1", 3, 1, "binary") + std::string(7, '\0'));
  const auto r = run_cli({"info", bad.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(r.err.rfind("cleanpath: error: " + bad.string() + ": binary data truncated", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(PcdCli, ConvertToBigEndianPcdFailsAndLeavesNoOutput) {
  TempDir d;
  write_pcd(d / "in.pcd", full_cloud(10, 1), Encoding::binary);
  TempDir out;
  const auto r = run_cli({"convert", (d / "in.pcd").string(), (out / "o.pcd").string(), "--encoding",
                          "binary_big_endian"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err.rfind("cleanpath: error: ", 0), 0u) << r.err;
  EXPECT_TRUE(out.entries().empty());
}

TEST(PcdCli, InfoJsonOnMilkCartonCountsNaN) {
  CLEANPATH_REQUIRE_SHARED(p, "data/pcl/milk_cartoon_all_small_clorox.pcd");
  const auto r = run_cli({"info", "--json", "--units", "m", p.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "pcd binary_compressed");
  EXPECT_EQ(j["points_in_file"], 307'200);
  EXPECT_EQ(j["non_finite_dropped"], 65'793);
  EXPECT_EQ(j["points"], 241'407);
  EXPECT_EQ(j["organized"]["width"], 640);
  EXPECT_EQ(j["organized"]["height"], 480);
}

}  // namespace

// ---- issue 15: a field named twice; control characters in messages -------------------------------

TEST(PcdBad, FieldNamedTwiceIsAnError) {
  // The first x won silently: FIELDS x y z x read the 4th column as nothing, and a file whose
  // writer meant the last x got the wrong coordinates.
  expect_bad(header("x y z x", "4 4 4 4", "F F F F", "", 1, 1, "ascii") + "1 2 3 4\n",
             "field 'x' appears twice in FIELDS (fields 1 and 4)", K::line, 3);
  expect_bad(header("x y z rgb intensity rgb", "4 4 4 4 4 4", "F F F U F U", "", 1, 1, "ascii") + "1 2 3 4 5 6\n",
             "field 'rgb' appears twice in FIELDS (fields 4 and 6)", K::line, 3);
  // PCL's "_" padding repeats legitimately.
  TempDir d;
  write_bytes(d / "pad.pcd", header("x _ y _ z", "4 4 4 4 4", "F F F F F", "", 1, 1, "ascii") + "1 0 2 0 3\n");
  const PointCloud c = read_pcd(d / "pad.pcd");
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.positions[0], Eigen::Vector3f(1, 2, 3));
}

TEST(PcdBad, ControlCharactersFromTheFileAreEscaped) {
  const std::string h = header("x y z", "4 4 4", "F F F", "1 1 1", 2, 1, "ascii");  // 11 lines
  expect_bad(h + "1 2 3\n4 \x1b[31m5 6\n", "'\\x1b[31m5' is not a number (field y)", K::line, 13);
  expect_bad(h + "1 2 3\n4 5" + std::string(1, '\0') + " 6\n", "'5\\x00' is not a number", K::line, 13);
  expect_bad("VERSION 0.7\nFIELDS x y z\x1b[2J\n", "field name 'z\\x1b[2J' contains a control character", K::line, 2);
  expect_bad("VERSION 0.7\n\x1b]0;title\x07\n", "not a PCD header line: '\\x1b]0;title\\x07'", K::line, 2);
}
