// The preprocess radix sort (src/preprocess/radix_sort.hpp) against std::stable_sort, for every
// key width (the digits are shared out evenly over the passes, so each width is its own case),
// and the same result for one and two threads.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

#include "preprocess/huge_vector.hpp"
#include "preprocess/radix_sort.hpp"

namespace cleanpath::test {
namespace {

template <typename Key>
void check_width(int bits, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const std::uint64_t max_key = bits >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << bits) - 1;
  // Few distinct keys for some widths (many ties: stability matters), all values otherwise.
  std::uniform_int_distribution<std::uint64_t> pick(0, max_key);
  detail::HugeVector<Key> keys(n);
  detail::HugeVector<std::uint32_t> values(n);
  for (std::size_t i = 0; i < n; ++i) {
    keys[i] = static_cast<Key>(bits % 3 == 0 ? pick(rng) & 0x7 : pick(rng));
    values[i] = static_cast<std::uint32_t>(i);
  }
  keys[n / 2] = static_cast<Key>(max_key);  // the bound itself
  std::vector<std::pair<Key, std::uint32_t>> want(n);
  for (std::size_t i = 0; i < n; ++i) want[i] = {keys[i], values[i]};
  std::stable_sort(want.begin(), want.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (int threads : {1, 2}) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, threads);
    auto k = keys;
    auto v = values;
    detail::radix_sort_pairs(k, v, static_cast<Key>(max_key));
    for (std::size_t i = 0; i < n; ++i) {
      ASSERT_EQ(k[i], want[i].first) << "bits " << bits << " threads " << threads << " slot " << i;
      ASSERT_EQ(v[i], want[i].second) << "bits " << bits << " threads " << threads << " slot " << i;
    }
  }
}

TEST(RadixSort, EveryKeyWidthSortsStablyLikeStdStableSort) {
  // More than 65536 pairs: several chunks, so the (digit, chunk) prefix order is exercised.
  for (int bits = 1; bits <= 32; ++bits) check_width<std::uint32_t>(bits, 150001, 100 + bits);
  for (int bits = 33; bits <= 64; bits += 3) check_width<std::uint64_t>(bits, 150001, 200 + bits);
  check_width<std::uint64_t>(64, 150001, 7);
}

TEST(RadixSort, TinyInputsAndAZeroBound) {
  for (std::size_t n : {0, 1, 2, 3, 17}) check_width<std::uint32_t>(9, n == 0 ? 1 : n, n);
  detail::HugeVector<std::uint32_t> k(5, 0), v(5);
  std::iota(v.begin(), v.end(), 0u);
  detail::radix_sort_pairs(k, v, std::uint32_t{0});  // all keys 0: nothing to sort, order kept
  for (std::uint32_t i = 0; i < 5; ++i) EXPECT_EQ(v[i], i);
}

}  // namespace
}  // namespace cleanpath::test
