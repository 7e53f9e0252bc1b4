#pragma once
// Stable parallel LSD radix sort of (key, value) pairs, private to preprocess/. Deterministic for
// any thread count: the input is cut into a fixed number of chunks (independent of the thread
// count), per-chunk digit histograms are combined in (digit, chunk) order, and each chunk scatters
// its elements in input order. Only the digits below the highest set bit of max_key are sorted.

#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>


namespace cleanpath::detail {

/// Sorts keys[] ascending (stable), permuting values[] alike. `max_key` bounds every key.
/// keys2 / values2 are scratch (grown as needed, contents lost; pass the same ones to several
/// sorts so that fresh memory is touched once: first-touch page faults cost more than the sort).
template <typename KeyVec, typename ValueVec, typename Key = typename KeyVec::value_type>
void radix_sort_pairs(KeyVec& keys, ValueVec& values, Key max_key, KeyVec& keys2, ValueVec& values2) {
  const std::size_t n = keys.size();
  if (n < 2) return;
  const int bits = std::bit_width(static_cast<std::uint64_t>(max_key));
  if (bits == 0) return;
  // As few passes as digits of at most 11 bits allow, the bits shared out evenly: 26-bit keys
  // (the 2 M radome's voxels) sort in three passes of 9 bits 1.4x faster than in 11 + 11 + 4
  // (and 1.8x faster than in two of 13: scattering to 8192 places at once thrashes the cache).
  constexpr int kMaxDigitBits = 11;
  const int passes = (bits + kMaxDigitBits - 1) / kMaxDigitBits;
  const int digit_bits = (bits + passes - 1) / passes;
  const std::size_t buckets = std::size_t{1} << digit_bits;
  // Fixed chunking: about 64k elements per chunk, at most 64 chunks.
  const std::size_t chunks = std::clamp<std::size_t>(n / 65536, 1, 64);
  const std::size_t per = (n + chunks - 1) / chunks;

  if (keys2.size() < n) keys2.resize(n);
  if (values2.size() < n) values2.resize(n);
  std::vector<std::size_t> hist(chunks * buckets);
  using Value = typename ValueVec::value_type;
  static_assert(std::is_same_v<Key, typename KeyVec::value_type>);
  (void)sizeof(Value);
  for (int pass = 0; pass < passes; ++pass) {
    const int shift = pass * digit_bits;
    std::fill(hist.begin(), hist.end(), 0);
    tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t c) {
      std::size_t* h = hist.data() + c * buckets;
      const std::size_t b = c * per, e = std::min(n, b + per);
      for (std::size_t i = b; i < e; ++i) ++h[(static_cast<std::uint64_t>(keys[i]) >> shift) & (buckets - 1)];
    });
    // Exclusive prefix in (digit, chunk) order: chunk c's elements of digit d follow chunk c-1's.
    std::size_t sum = 0;
    for (std::size_t d = 0; d < buckets; ++d)
      for (std::size_t c = 0; c < chunks; ++c) {
        std::size_t& h = hist[c * buckets + d];
        const std::size_t t = h;
        h = sum;
        sum += t;
      }
    tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t c) {
      std::size_t* h = hist.data() + c * buckets;
      const std::size_t b = c * per, e = std::min(n, b + per);
      for (std::size_t i = b; i < e; ++i) {
        const std::size_t pos = h[(static_cast<std::uint64_t>(keys[i]) >> shift) & (buckets - 1)]++;
        keys2[pos] = keys[i];
        values2[pos] = values[i];
      }
    });
    keys.swap(keys2);
    values.swap(values2);
  }
}

template <typename KeyVec, typename ValueVec, typename Key = typename KeyVec::value_type>
void radix_sort_pairs(KeyVec& keys, ValueVec& values, Key max_key) {
  KeyVec keys2;
  ValueVec values2;
  radix_sort_pairs(keys, values, max_key, keys2, values2);
}

}  // namespace cleanpath::detail
