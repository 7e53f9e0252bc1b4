// Statistical outlier removal against a brute-force implementation of paper eqs. 1-4.
#include <gtest/gtest.h>

#include "brute_force.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/preprocess/outlier_removal.hpp"

namespace cleanpath::test {
namespace {

struct BruteSor {
  std::vector<double> dbar;
  double mu = 0, sigma = 0;
  std::vector<std::uint8_t> keep;
};

BruteSor brute_sor(const PointCloud& c, int k, double std_mul) {
  BruteSor b;
  const std::size_t n = c.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto nb = bf_knn(c, c.positions[i].cast<double>(), std::size_t(k), i);
    // Eq. 1 over the distances nearest first, in the summation order outlier_removal.cpp
    // documents (four running sums over j mod 4, combined pairwise, then the last k mod 4), so
    // the values agree to the bit.
    const std::size_t m4 = nb.size() / 4 * 4;
    double r[4] = {0, 0, 0, 0};
    for (std::size_t j = 0; j < m4; ++j) r[j % 4] += std::sqrt(nb[j].dist2);
    double s = (r[0] + r[1]) + (r[2] + r[3]);
    for (std::size_t j = m4; j < nb.size(); ++j) s += std::sqrt(nb[j].dist2);
    b.dbar.push_back(s / k);  // eq. 2
  }
  for (double d : b.dbar) b.mu += d;
  b.mu /= double(n);                                    // eq. 3
  for (double d : b.dbar) b.sigma += (d - b.mu) * (d - b.mu);
  b.sigma = std::sqrt(b.sigma / double(n - 1));         // eq. 4
  for (double d : b.dbar) b.keep.push_back(d > b.mu + std_mul * b.sigma ? 0 : 1);
  return b;
}

TEST(OutlierRemoval, KeptSetEqualsBruteForceEqs1To4) {
  const PointCloud c = shell_cloud(1500, 50, 17);
  for (const auto& [k, s] : {std::pair{50, 1.0}, std::pair{10, 0.5}, std::pair{1, 2.0}}) {
    const BruteSor want = brute_sor(c, k, s);
    const NeighbourIndex index(c);
    const OutlierStats st = outlier_statistics(c, index, {true, k, s});
    EXPECT_EQ(st.mean_distance, want.dbar);
    EXPECT_DOUBLE_EQ(st.mu, want.mu);
    EXPECT_DOUBLE_EQ(st.sigma, want.sigma);
    std::size_t removed = 0;
    const PointCloud got = remove_statistical_outliers(c, {true, k, s}, &removed);
    PointCloud expect = c;
    expect.filter(want.keep);
    EXPECT_EQ(got.positions, expect.positions) << "k " << k << " std " << s;
    EXPECT_EQ(removed, c.size() - expect.size());
  }
}

TEST(OutlierRemoval, RemovesPointsFarFromAPlaneAndKeepsThePlane) {
  // A 1 mm grid on z = 0 plus 50 points 20-60 mm above it: with k = 8 the plane points have
  // d̄ about 1.4 mm, the far points tens of mm; every far point must go.
  PointCloud c;
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 100; ++x) c.positions.emplace_back(float(x), float(y), 0.f);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 99), h(20, 60);
  for (int i = 0; i < 50; ++i) c.positions.emplace_back(float(u(rng)), float(u(rng)), float(h(rng)));
  std::size_t removed = 0;
  const PointCloud got = remove_statistical_outliers(c, {true, 8, 1.0}, &removed);
  for (const auto& p : got.positions) EXPECT_EQ(p.z(), 0.f);
  EXPECT_GE(got.size(), 9990u);  // at most the corners' handful of plane points go
  EXPECT_EQ(removed, c.size() - got.size());
}

TEST(OutlierRemoval, DisabledPassesTheCloudThrough) {
  const PointCloud c = shell_cloud(100, 10, 1);
  std::size_t removed = 99;
  EXPECT_EQ(remove_statistical_outliers(c, {false, 50, 1.0}, &removed).positions, c.positions);
  EXPECT_EQ(removed, 0u);
}

void expect_error(const PointCloud& c, const OutlierRemovalParams& p, const std::string& part) {
  try {
    remove_statistical_outliers(c, p);
    FAIL() << "no error for " << part;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(OutlierRemoval, BadParametersAndTooFewPointsAreClearErrors) {
  const PointCloud c = shell_cloud(100, 0, 1);
  expect_error(c, {true, 0, 1.0}, "k (neighbours per point) must be >= 1, got 0");
  expect_error(c, {true, -3, 1.0}, "must be >= 1, got -3");
  expect_error(c, {true, 10, -0.5}, "std_mul must be a finite number >= 0");
  expect_error(c, {true, 10, std::nan("")}, "std_mul must be a finite number >= 0");
  expect_error(c, {true, 100, 1.0}, "the cloud has 100 points; k = 100 needs at least 101");
  expect_error(PointCloud{}, {true, 50, 1.0}, "the cloud has 0 points");
  // Exactly k + 1 points is enough.
  EXPECT_NO_THROW(remove_statistical_outliers(shell_cloud(51, 0, 2), {true, 50, 1.0}));
}

TEST(OutlierRemoval, SameResultForOneAndTwoThreads) {
  const PointCloud c = shell_cloud(60000, 600, 19, 300.0);
  PointCloud one, two;
  {
    tbb::global_control g(tbb::global_control::max_allowed_parallelism, 1);
    one = remove_statistical_outliers(c, {});
  }
  {
    tbb::global_control g(tbb::global_control::max_allowed_parallelism, 2);
    two = remove_statistical_outliers(c, {});
  }
  EXPECT_EQ(one.positions, two.positions);
  EXPECT_LT(one.size(), c.size());
}

}  // namespace
}  // namespace cleanpath::test
