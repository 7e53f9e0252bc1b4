// The neighbour engine against brute force: every query's neighbours identical (indices, distances,
// order, ties by index), through the grid path, the k-d tree path and the single queries.
#include <gtest/gtest.h>

#include <mutex>

#include "brute_force.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/preprocess/neighbours.hpp"

namespace cleanpath::test {
namespace {

/// for_each_knn(k) collected per point.
std::vector<std::vector<Neighbour>> batch_knn(const NeighbourIndex& index, std::size_t k) {
  std::vector<std::vector<Neighbour>> got(index.size());
  std::vector<int> calls(index.size(), 0);
  index.for_each_knn(k, [&](std::size_t i, std::span<const Neighbour> nb) {
    got[i].assign(nb.begin(), nb.end());
    ++calls[i];  // each i is visited by exactly one task
  });
  for (int c : calls) EXPECT_EQ(c, 1);
  return got;
}

void expect_knn_matches_brute_force(const PointCloud& c, std::size_t k, double cell_mm) {
  const NeighbourIndex index(c, {cell_mm});
  const auto got = batch_knn(index, k);
  std::size_t mismatches = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const auto want = bf_knn(c, c.positions[i].cast<double>(), k, i);
    if (got[i] != want) ++mismatches;
  }
  EXPECT_EQ(mismatches, 0u) << "k = " << k << ", cell = " << cell_mm << " (auto " << index.cell_mm() << ")";
}

TEST(Neighbours, KnnMatchesBruteForceOnNoisyShellWithOutliers) {
  const PointCloud c = shell_cloud(1500, 30, 7);
  for (std::size_t k : {1, 8, 50}) expect_knn_matches_brute_force(c, k, 0.0);
}

TEST(Neighbours, KnnMatchesBruteForceOnUniformCube) {
  const PointCloud c = cube_cloud(1200, 3);
  for (std::size_t k : {1, 12, 50}) expect_knn_matches_brute_force(c, k, 0.0);
}

TEST(Neighbours, TiesAreBrokenByIndexOnALatticeWithDuplicates) {
  const PointCloud c = lattice_cloud(10, 5);  // every distance is sqrt of an integer: many ties
  for (std::size_t k : {1, 6, 26, 50}) expect_knn_matches_brute_force(c, k, 0.0);
}

TEST(Neighbours, AnyCellSizeGivesTheSameExactAnswer) {
  // Tiny cells force ring growth and the k-d tree fallback; a huge cell puts all in one block.
  const PointCloud c = shell_cloud(1000, 20, 11);
  for (double cell : {0.05, 1.0, 7.0, 1000.0}) expect_knn_matches_brute_force(c, 20, cell);
}

TEST(Neighbours, AKHintGrowsTheCellsForLargeKNeverChangesTheAnswer) {
  // k = 50 on a shell: the hint sizes the cells from the sampled k-th distance (larger than the
  // default ~8 points per cell); the answers stay the brute force's, for every k.
  const PointCloud c = shell_cloud(3000, 30, 5);
  const NeighbourIndex plain(c);
  NeighbourIndexParams p;
  p.k_hint = 50;
  const NeighbourIndex hinted(c, p);
  EXPECT_GT(hinted.cell_mm(), 1.05 * plain.cell_mm());
  p.k_hint = 2;  // small k: never smaller cells than the default
  EXPECT_EQ(NeighbourIndex(c, p).cell_mm(), plain.cell_mm());
  for (std::size_t k : {1, 20, 50}) {
    const auto got = batch_knn(hinted, k);
    std::size_t bad = 0;
    for (std::size_t i = 0; i < c.size(); ++i)
      if (got[i] != bf_knn(c, c.positions[i].cast<double>(), k, i)) ++bad;
    EXPECT_EQ(bad, 0u) << "k = " << k << ", cell " << hinted.cell_mm();
  }
}

TEST(Neighbours, DistanceOnlyBatchMatchesBruteForce) {
  for (const PointCloud& c : {shell_cloud(1200, 40, 23), lattice_cloud(8, 2)}) {
    const NeighbourIndex index(c);
    for (std::size_t k : {1, 9, 50}) {
      std::vector<std::vector<double>> got(c.size());
      index.for_each_knn_distances(k, [&](std::size_t i, std::span<const double> d2) { got[i].assign(d2.begin(), d2.end()); });
      std::size_t bad = 0;
      for (std::size_t i = 0; i < c.size(); ++i) {
        std::vector<double> want;
        for (const auto& nb : bf_knn(c, c.positions[i].cast<double>(), k, i)) want.push_back(nb.dist2);
        if (got[i] != want) ++bad;
      }
      EXPECT_EQ(bad, 0u) << "k = " << k;
    }
  }
}

TEST(Neighbours, KGreaterThanCloudGivesAllOtherPoints) {
  const PointCloud c = cube_cloud(30, 1);
  const NeighbourIndex index(c);
  const auto got = batch_knn(index, 100);
  for (std::size_t i = 0; i < c.size(); ++i) EXPECT_EQ(got[i].size(), 29u);
  const KnnTable t = index.knn_all(100);
  EXPECT_EQ(t.k, 29u);
}

TEST(Neighbours, KnnTableHoldsTheBatchAnswer) {
  const PointCloud c = shell_cloud(2000, 20, 2);
  const NeighbourIndex index(c);
  const KnnTable t = index.knn_all(10);
  ASSERT_EQ(t.k, 10u);
  ASSERT_EQ(t.index.size(), c.size() * 10);
  for (std::size_t i = 0; i < c.size(); i += 37) {
    const auto want = bf_knn(c, c.positions[i].cast<double>(), 10, i);
    for (std::size_t j = 0; j < 10; ++j) {
      EXPECT_EQ(t.neighbours_of(i)[j], want[j].index);
      EXPECT_FLOAT_EQ(t.distance[i * 10 + j], static_cast<float>(std::sqrt(want[j].dist2)));
    }
  }
}

TEST(Neighbours, RadiusMatchesBruteForce) {
  const PointCloud c = shell_cloud(1200, 30, 9);
  for (double cell : {0.0, 0.2}) {
    const NeighbourIndex index(c, {cell});
    for (double r : {0.0, 2.0, 6.5, 30.0}) {
      std::vector<std::vector<Neighbour>> got(c.size());
      index.for_each_radius(r, [&](std::size_t i, std::span<const Neighbour> nb) { got[i].assign(nb.begin(), nb.end()); });
      std::size_t bad = 0;
      for (std::size_t i = 0; i < c.size(); ++i)
        if (got[i] != bf_radius(c, c.positions[i].cast<double>(), r, i)) ++bad;
      EXPECT_EQ(bad, 0u) << "r = " << r << " cell " << cell;
    }
  }
}

TEST(Neighbours, SingleQueriesAtArbitraryPointsMatchBruteForce) {
  const PointCloud c = lattice_cloud(10, 3);
  const NeighbourIndex index(c);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-3.0, 12.0);
  for (int t = 0; t < 200; ++t) {
    // Half the queries sit on lattice points or half-way between (exact ties).
    Eigen::Vector3d q(u(rng), u(rng), u(rng));
    if (t % 2 == 0) q = (q * 2).array().round() / 2;
    EXPECT_EQ(index.knn(q, 7), bf_knn(c, q, 7)) << q.transpose();
    EXPECT_EQ(index.radius(q, 1.5), bf_radius(c, q, 1.5)) << q.transpose();
  }
  EXPECT_TRUE(index.radius(Eigen::Vector3d::Zero(), -1.0).empty());
}

// any_within against brute force: queries inside and far outside the cloud's box, on lattice points
// and half-way between them (radii exactly at a point's distance: "<= r" must hold), for several cell
// sizes (the grid block path and, for a large radius over small cells, the tree path).
TEST(Neighbours, AnyWithinMatchesBruteForce) {
  const PointCloud c = lattice_cloud(10, 3);
  const PointCloud shell = shell_cloud(3000, 40, 21);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-30.0, 40.0), ur(0.0, 6.0);
  std::size_t checked = 0, hits = 0;
  for (const PointCloud* cloud : {&c, &shell})
    for (double cell : {0.0, 0.3, 5.0}) {
      const NeighbourIndex index(*cloud, {cell});
      for (int t = 0; t < 400; ++t) {
        Eigen::Vector3d q(u(rng), u(rng), u(rng));
        if (cloud == &shell) q *= 4;
        if (t % 2 == 0) q = (q * 2).array().round() / 2;
        const auto all = bf_knn(*cloud, q, 1);
        ASSERT_FALSE(all.empty());
        for (double r : {ur(rng), std::sqrt(all.front().dist2), 0.0, 40.0}) {
          const bool want = all.front().dist2 <= r * r;
          EXPECT_EQ(index.any_within(q, r), want) << q.transpose() << " r " << r << " cell " << cell;
          ++checked;
          hits += want;
        }
      }
      EXPECT_FALSE(index.any_within(Eigen::Vector3d::Zero(), -1.0));
    }
  EXPECT_GT(hits, checked / 4);       // both answers are exercised
  EXPECT_LT(hits, checked - checked / 4);
  const PointCloud none;
  EXPECT_FALSE(NeighbourIndex(none).any_within(Eigen::Vector3d::Zero(), 1e9));
}

TEST(Neighbours, SameAnswerForOneAndTwoThreads) {
  const PointCloud c = shell_cloud(20000, 200, 13);
  KnnTable one, two;
  {
    tbb::global_control g(tbb::global_control::max_allowed_parallelism, 1);
    one = NeighbourIndex(c).knn_all(50);
  }
  {
    tbb::global_control g(tbb::global_control::max_allowed_parallelism, 2);
    two = NeighbourIndex(c).knn_all(50);
  }
  EXPECT_EQ(one.index, two.index);
  EXPECT_EQ(one.distance, two.distance);
}

TEST(Neighbours, EmptyAndTinyClouds) {
  const NeighbourIndex empty{PointCloud{}};
  EXPECT_EQ(empty.size(), 0u);
  EXPECT_TRUE(empty.knn(Eigen::Vector3d::Zero(), 3).empty());
  int calls = 0;
  empty.for_each_knn(3, [&](std::size_t, std::span<const Neighbour>) { ++calls; });
  EXPECT_EQ(calls, 0);
  PointCloud one;
  one.positions.emplace_back(1.f, 2.f, 3.f);
  const NeighbourIndex single(one);
  single.for_each_knn(5, [&](std::size_t i, std::span<const Neighbour> nb) {
    EXPECT_EQ(i, 0u);
    EXPECT_TRUE(nb.empty());
    ++calls;
  });
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(median_nn_spacing(one), 0.0);
  EXPECT_EQ(median_nn_spacing(PointCloud{}), 0.0);
}

TEST(Neighbours, NonFinitePositionIsAClearError) {
  PointCloud c = cube_cloud(10, 1);
  c.positions[4].y() = std::numeric_limits<float>::quiet_NaN();
  try {
    const NeighbourIndex index(c);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("point 4 has a non-finite coordinate"), std::string::npos) << e.what();
  }
}

TEST(Neighbours, MedianSpacingOfALatticeIsItsPitch) {
  PointCloud c;
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 60; ++x) c.positions.emplace_back(2.5f * float(x), 2.5f * float(y), 7.f);
  EXPECT_DOUBLE_EQ(median_nn_spacing(c), 2.5);
  EXPECT_DOUBLE_EQ(median_nn_spacing(c, 17), 2.5);
  // A duplicate point's nearest other point is at distance 0.
  PointCloud d;
  for (int i = 0; i < 5; ++i) d.positions.emplace_back(float(i), 0.f, 0.f);
  d.positions.push_back(d.positions[0]);
  d.positions.push_back(d.positions[1]);
  d.positions.push_back(d.positions[2]);
  // 8 points: nn distances 0,0,0,1,1,0,0,0 -> median 0.
  EXPECT_DOUBLE_EQ(median_nn_spacing(d), 0.0);
}

}  // namespace
}  // namespace cleanpath::test
