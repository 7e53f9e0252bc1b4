// Voxel grid against a brute-force std::map of voxels: same voxels, same centroids, same order.
#include <gtest/gtest.h>

#include <array>

#include "brute_force.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/preprocess/voxel_grid.hpp"

namespace cleanpath::test {
namespace {

/// Reference: voxel (floor(p/leaf) per axis, in double) -> sums in input order; map order (z,y,x).
PointCloud brute_voxel(const PointCloud& c, const Eigen::Vector3d& leaf) {
  struct Acc {
    double x = 0, y = 0, z = 0, n = 0, i = 0;
    Eigen::Vector3d nrm = Eigen::Vector3d::Zero();
    std::uint64_t r = 0, g = 0, b = 0;
  };
  std::map<std::array<std::int64_t, 3>, Acc> m;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const Eigen::Vector3f& p = c.positions[k];
    const std::array<std::int64_t, 3> key{static_cast<std::int64_t>(std::floor(double{p.z()} / leaf.z())),
                                          static_cast<std::int64_t>(std::floor(double{p.y()} / leaf.y())),
                                          static_cast<std::int64_t>(std::floor(double{p.x()} / leaf.x()))};
    Acc& a = m[key];
    a.x += p.x(), a.y += p.y(), a.z += p.z(), a.n += 1;
    if (c.has_intensity()) a.i += c.intensity[k];
    if (c.has_normals()) a.nrm += c.normals[k].cast<double>();
    if (c.has_colors()) a.r += c.colors[k].r, a.g += c.colors[k].g, a.b += c.colors[k].b;
  }
  PointCloud out;
  for (const auto& [key, a] : m) {
    out.positions.emplace_back(float(a.x / a.n), float(a.y / a.n), float(a.z / a.n));
    if (c.has_intensity()) out.intensity.push_back(float(a.i / a.n));
    if (c.has_normals()) out.normals.push_back(a.nrm.norm() > 1e-12 * a.n ? Eigen::Vector3f((a.nrm / a.nrm.norm()).cast<float>()) : Eigen::Vector3f::Zero());
    if (c.has_colors())
      out.colors.push_back({std::uint8_t(std::lround(double(a.r) / a.n)), std::uint8_t(std::lround(double(a.g) / a.n)),
                            std::uint8_t(std::lround(double(a.b) / a.n))});
  }
  return out;
}

void expect_same(const PointCloud& got, const PointCloud& want) {
  ASSERT_EQ(got.size(), want.size());
  EXPECT_EQ(got.positions, want.positions);
  EXPECT_EQ(got.normals, want.normals);
  EXPECT_EQ(got.colors, want.colors);
  EXPECT_EQ(got.intensity, want.intensity);
}

PointCloud with_attributes(PointCloud c, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::normal_distribution<double> g(0, 1);
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.colors.push_back({std::uint8_t(byte(rng)), std::uint8_t(byte(rng)), std::uint8_t(byte(rng))});
    c.intensity.push_back(float(byte(rng)) / 7.f);
    c.normals.push_back(Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized().cast<float>());
  }
  return c;
}

TEST(VoxelGrid, CentroidsAndAttributesMatchBruteForce) {
  const PointCloud c = with_attributes(shell_cloud(40000, 400, 21), 3);
  for (const Eigen::Vector3d& leaf : {Eigen::Vector3d(3, 3, 3), Eigen::Vector3d(1.5, 4, 0.7), Eigen::Vector3d(50, 50, 50)}) {
    const PointCloud got = voxel_grid(c, {leaf});
    expect_same(got, brute_voxel(c, leaf));
    EXPECT_TRUE(got.consistent());
  }
}

TEST(VoxelGrid, CentroidIsTheMeanOfItsVoxel) {
  PointCloud c;
  c.positions = {{0.5f, 0.5f, 0.5f}, {1.5f, 0.5f, 0.5f}, {2.9f, 2.9f, 2.9f}, {3.1f, 0.f, 0.f}, {-0.1f, 0.f, 0.f}};
  c.colors = {{10, 20, 30}, {20, 30, 41}, {0, 0, 0}, {1, 1, 1}, {2, 2, 2}};
  const PointCloud got = voxel_grid(c, {Eigen::Vector3d(3, 3, 3)});
  // Voxels sorted by (z, y, x): (-1,0,0) then (0,0,0) then (1,0,0).
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got.positions[0], Eigen::Vector3f(-0.1f, 0.f, 0.f));
  EXPECT_NEAR(got.positions[1].x(), (0.5 + 1.5 + 2.9) / 3, 1e-6);
  EXPECT_NEAR(got.positions[1].y(), (0.5 + 0.5 + 2.9) / 3, 1e-6);
  EXPECT_EQ(got.colors[1], (Rgb{10, 17, 24}));  // 30/3, 50/3 = 16.67, 71/3 = 23.67 rounded
  EXPECT_EQ(got.positions[2], Eigen::Vector3f(3.1f, 0.f, 0.f));
}

TEST(VoxelGrid, OppositeNormalsAverageToZeroNotNaN) {
  PointCloud c;
  c.positions = {{0.1f, 0.1f, 0.1f}, {0.2f, 0.2f, 0.2f}};
  c.normals = {{0, 0, 1}, {0, 0, -1}};
  const PointCloud got = voxel_grid(c, {Eigen::Vector3d(1, 1, 1)});
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got.normals[0], Eigen::Vector3f::Zero());
}

TEST(VoxelGrid, HugeOffsetsWithSmallLeavesLoseNothing) {
  // 1e7 mm offsets (float step 1 mm there): every distinct point keeps its own 0.25 mm voxel.
  PointCloud c;
  for (int z = 0; z < 20; ++z)
    for (int y = 0; y < 20; ++y)
      for (int x = 0; x < 20; ++x) c.positions.emplace_back(1e7f + float(x), -1e7f + float(y), 1e7f + float(z));
  const PointCloud got = voxel_grid(c, {Eigen::Vector3d(0.25, 0.25, 0.25)});
  EXPECT_EQ(got.size(), c.size());
  expect_same(got, brute_voxel(c, Eigen::Vector3d(0.25, 0.25, 0.25)));
}

TEST(VoxelGrid, IndexBoxBeyond32And64BitsStillExact) {
  // Spread +-1e7 mm with 0.01 mm leaves: 2e9 voxels per axis, 8e27 in the box (> 2^64).
  PointCloud c = shell_cloud(3000, 0, 5);
  c.positions.emplace_back(-1e7f, -1e7f, -1e7f);
  c.positions.emplace_back(1e7f, 1e7f, 1e7f);
  for (double leaf : {0.01, 0.5, 1e-4}) {
    const Eigen::Vector3d l(leaf, leaf, leaf);
    expect_same(voxel_grid(c, {l}), brute_voxel(c, l));
  }
  // Between 2^32 and 2^64 voxels: the 64-bit key path.
  const PointCloud s = shell_cloud(3000, 30, 6);
  expect_same(voxel_grid(s, {Eigen::Vector3d(0.05, 0.05, 0.05)}), brute_voxel(s, Eigen::Vector3d(0.05, 0.05, 0.05)));
}

TEST(VoxelGrid, LeafSoSmallThatIndicesOverflowIsAClearError) {
  PointCloud c;
  c.positions = {{0, 0, 0}, {1e30f, 0, 0}};
  try {
    voxel_grid(c, {Eigen::Vector3d(1e-3, 1e-3, 1e-3)});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("point 1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("2^62"), std::string::npos) << e.what();
  }
}

TEST(VoxelGrid, NonPositiveLeafSwitchesTheFilterOffNaNIsAnError) {
  const PointCloud c = shell_cloud(500, 0, 1);
  for (const Eigen::Vector3d& leaf : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(3, -1, 3), Eigen::Vector3d(3, 3, 0)}) {
    VoxelGridParams p{leaf};
    EXPECT_FALSE(p.enabled());
    EXPECT_EQ(voxel_grid(c, p).positions, c.positions);
  }
  EXPECT_THROW(voxel_grid(c, {Eigen::Vector3d(3, std::nan(""), 3)}), Error);
  EXPECT_THROW(voxel_grid(c, {Eigen::Vector3d(3, 3, INFINITY)}), Error);
  EXPECT_TRUE(voxel_grid(PointCloud{}, {}).empty());
}

TEST(VoxelGrid, SameBytesForOneAndTwoThreads) {
  const PointCloud c = with_attributes(shell_cloud(300000, 3000, 8, 400.0), 9);
  PointCloud one, two;
  {
    tbb::global_control g(tbb::global_control::max_allowed_parallelism, 1);
    one = voxel_grid(c, {});
  }
  {
    tbb::global_control g(tbb::global_control::max_allowed_parallelism, 2);
    two = voxel_grid(c, {});
  }
  expect_same(one, two);
  EXPECT_GT(one.size(), 1000u);
}

}  // namespace
}  // namespace cleanpath::test
