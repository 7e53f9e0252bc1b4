// The neighbour engine's AVX-512 kernels (src/preprocess/simd.hpp) against their portable
// definitions, bit for bit, and the whole distance-only batch with the kernels on and off. Skipped
// (with a message) on CPUs without AVX-512F, where the kernels never run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "brute_force.hpp"
#include "cleanpath/preprocess/neighbours.hpp"
#include "preprocess/simd.hpp"

namespace cleanpath::test {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

#define REQUIRE_AVX512()                                                          \
  if (!detail::avx512_active()) GTEST_SKIP() << "this CPU has no AVX-512F: the kernels never run here"

TEST(Simd, Sort64MatchesStdSortWithTiesZerosAndInfinities) {
  REQUIRE_AVX512();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 100.0);
  std::uniform_int_distribution<int> small(0, 6);
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<double> v(64);
    const int kind = trial % 4;
    for (double& x : v) {
      if (kind == 0) x = u(rng);
      else if (kind == 1) x = small(rng);              // many ties
      else if (kind == 2) x = small(rng) == 0 ? std::numeric_limits<double>::infinity() : u(rng);
      else x = small(rng) < 2 ? 0.0 : u(rng) * 1e-300;  // zeros, subnormals
    }
    if (trial % 7 == 0) std::sort(v.begin(), v.end());                   // already sorted
    if (trial % 11 == 0) std::sort(v.begin(), v.end(), std::greater<>());  // reversed
    std::vector<double> want = v;
    std::sort(want.begin(), want.end());
    detail::sort64_avx512(v.data());
    for (int j = 0; j < 64; ++j) ASSERT_TRUE(same_bits(v[j], want[j])) << "trial " << trial << " slot " << j;
  }
}

TEST(Simd, DistancesWithinMatchTheEngineFormulaForEveryLength) {
  REQUIRE_AVX512();
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<float> u(-500.0f, 500.0f);
  for (std::size_t m = 0; m <= 70; ++m) {
    std::vector<double> x(m), y(m), z(m);
    for (std::size_t j = 0; j < m; ++j) x[j] = u(rng), y[j] = u(rng), z[j] = u(rng);
    const double qx = u(rng), qy = u(rng), qz = u(rng);
    std::vector<double> want_d2(m), want_out;
    for (std::size_t j = 0; j < m; ++j) {
      const double dx = x[j] - qx, dy = y[j] - qy, dz = z[j] - qz;
      want_d2[j] = dx * dx + dy * dy + dz * dz;
    }
    // A threshold that keeps about half (and one exactly equal to a value: <= keeps it).
    const double g = m == 0 ? 1.0 : want_d2[m / 2];
    for (double d : want_d2)
      if (d <= g) want_out.push_back(d);
    std::vector<double> d2(m + 8, -1.0), out(m + 8, -1.0);
    const std::size_t cnt = detail::distances_within_avx512(x.data(), y.data(), z.data(), m, qx, qy, qz, g,
                                                            d2.data(), out.data());
    ASSERT_EQ(cnt, want_out.size()) << "m = " << m;
    for (std::size_t j = 0; j < m; ++j) ASSERT_TRUE(same_bits(d2[j], want_d2[j])) << "m " << m << " j " << j;
    for (std::size_t j = 0; j < cnt; ++j) ASSERT_TRUE(same_bits(out[j], want_out[j])) << "m " << m << " j " << j;
    for (std::size_t j = m; j < m + 8; ++j) ASSERT_EQ(d2[j], -1.0) << "wrote past d2[m) at m = " << m;
  }
}

TEST(Simd, DistanceBatchIsTheSameWithAndWithoutTheKernels) {
  REQUIRE_AVX512();
  const PointCloud c = shell_cloud(6000, 40, 23);
  const NeighbourIndex index(c, NeighbourIndexParams{0.0, 50});
  auto run = [&](bool avx) {
    const bool before = detail::set_avx512_enabled(avx);
    std::vector<double> all(c.size() * 50);
    index.for_each_knn_distances(50, [&](std::size_t i, std::span<const double> nb) {
      std::copy(nb.begin(), nb.end(), all.begin() + static_cast<std::ptrdiff_t>(i * 50));
    });
    detail::set_avx512_enabled(before);
    return all;
  };
  const auto with = run(true), without = run(false);
  ASSERT_EQ(with.size(), without.size());
  for (std::size_t j = 0; j < with.size(); ++j) ASSERT_TRUE(same_bits(with[j], without[j])) << j;
  // And both are the brute force's (a sample of queries).
  for (std::size_t i = 0; i < c.size(); i += 97) {
    const auto want = bf_knn(c, c.positions[i].cast<double>(), 50, i);
    for (std::size_t j = 0; j < 50; ++j) ASSERT_TRUE(same_bits(with[i * 50 + j], want[j].dist2)) << i;
  }
}

}  // namespace
}  // namespace cleanpath::test
