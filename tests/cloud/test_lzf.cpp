// LZF codec: round trips on random, repetitive and incompressible data, decoding of hand-made
// streams written from the format description, and every kind of corrupt stream.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "cleanpath/core/parallel.hpp"
#include "cloud/lzf.hpp"

namespace cleanpath {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes compress(const Bytes& in) {
  Bytes out(lzf::compress_bound(in.size()));
  out.resize(lzf::compress(in, out));
  return out;
}

Bytes decompress_ok(const Bytes& packed, std::size_t size) {
  Bytes out(size);
  const lzf::DecodeResult r = lzf::decompress(packed, out);
  EXPECT_TRUE(r.ok) << r.what << " at " << r.error_at;
  EXPECT_EQ(r.written, size);
  return out;
}

Bytes random_bytes(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  Bytes b(n);
  for (auto& x : b) x = static_cast<std::uint8_t>(rng());
  return b;
}

// Floats of a smooth surface, like the blocks of a PCD file: compressible, but not trivially.
Bytes float_bytes(std::size_t n) {
  Bytes b(n * 4);
  for (std::size_t i = 0; i < n; ++i) {
    const float v = 1.0f + static_cast<float>(i % 640) * 0.001f;
    std::memcpy(b.data() + 4 * i, &v, 4);
  }
  return b;
}

void expect_round_trip(const Bytes& in) {
  const Bytes packed = compress(in);
  EXPECT_LE(packed.size(), lzf::compress_bound(in.size()));
  EXPECT_EQ(decompress_ok(packed, in.size()), in);
}

TEST(Lzf, RoundTripSmallAndEdgeSizes) {
  for (std::size_t n : {0, 1, 2, 3, 4, 31, 32, 33, 64, 263, 264, 265, 8191, 8192, 8193, 20000})
    expect_round_trip(random_bytes(n, static_cast<std::uint32_t>(n)));
  for (std::size_t n : {1, 2, 3, 4, 5, 100, 265, 1000}) expect_round_trip(Bytes(n, 7));
}

TEST(Lzf, RoundTripRandomIsBoundedExpansion) {
  const Bytes in = random_bytes(3'000'000, 42);
  const Bytes packed = compress(in);
  // Incompressible: literal runs of 32 bytes cost 33, so at most 1/32 larger (plus one byte).
  EXPECT_LE(packed.size(), in.size() + in.size() / 32 + 1);
  EXPECT_GE(packed.size(), in.size());
  EXPECT_EQ(decompress_ok(packed, in.size()), in);
}

TEST(Lzf, RepetitiveDataCompressesNearTheFormatLimit) {
  const Bytes zeros(1'000'000, 0);
  const Bytes packed = compress(zeros);
  // Each 3-byte back-reference yields at most 264 bytes (88:1); a run should come close to that.
  EXPECT_LT(packed.size(), zeros.size() / 80);
  EXPECT_EQ(decompress_ok(packed, zeros.size()), zeros);

  for (std::size_t period : {2, 3, 7, 100, 5000, 9000}) {  // 9000 > the 8192-byte window
    Bytes in(200'000);
    const Bytes unit = random_bytes(period, static_cast<std::uint32_t>(period));
    for (std::size_t i = 0; i < in.size(); ++i) in[i] = unit[i % period];
    const Bytes p = compress(in);
    if (period <= 8192) { EXPECT_LT(p.size(), in.size() / 20) << "period " << period; }
    EXPECT_EQ(decompress_ok(p, in.size()), in) << "period " << period;
  }
  const Bytes f = float_bytes(500'000);
  const Bytes pf = compress(f);
  EXPECT_LT(pf.size(), f.size() / 2);
  EXPECT_EQ(decompress_ok(pf, f.size()), f);
}

TEST(Lzf, ChunkedIsOneValidStreamAndThreadCountIndependent) {
  Bytes in = float_bytes(900'000);  // 3.6 MB, plus 0.5 MB of noise below
  const Bytes noise = random_bytes(500'000, 3);
  in.insert(in.end(), noise.begin(), noise.end());
  set_thread_count(1);
  const Bytes one = lzf::compress_chunked(in);
  set_thread_count(2);
  const Bytes two = lzf::compress_chunked(in);
  set_thread_count(0);
  EXPECT_EQ(one, two);
  EXPECT_EQ(decompress_ok(one, in.size()), in);
  EXPECT_TRUE(lzf::compress_chunked({}).empty());
  // The parts written into one scratch buffer are the same stream.
  Bytes scratch(lzf::chunks_bound(in.size()));
  const auto parts = lzf::compress_chunks(in, scratch);
  EXPECT_EQ(parts.size(), 4u);  // 4.1 MB: three full 1 MiB chunks and a partial one
  Bytes joined;
  for (const auto& p : parts) joined.insert(joined.end(), p.begin(), p.end());
  EXPECT_EQ(joined, one);
}

TEST(Lzf, DecodesHandMadeStreams) {
  // Literal run "abc" (control 2 = three bytes).
  EXPECT_EQ(decompress_ok({2, 'a', 'b', 'c'}, 3), (Bytes{'a', 'b', 'c'}));
  // "a", then a reference of length 1+2 = 3 at distance 0+1 = 1: overlapping copy -> "aaaa".
  EXPECT_EQ(decompress_ok({0, 'a', 1 << 5, 0}, 4), Bytes(4, 'a'));
  // "xy", then reference L=7 extended by 3 -> 12 bytes at distance 2 -> "xy" repeated.
  Bytes xy;
  for (int i = 0; i < 7; ++i) xy.insert(xy.end(), {'x', 'y'});
  EXPECT_EQ(decompress_ok({1, 'x', 'y', 7 << 5, 3, 1}, 14), xy);
  // A far reference: 300 literal bytes, then copy 5 bytes from distance 300 (= 299 + 1).
  Bytes lit = random_bytes(300, 9), stream;
  for (std::size_t at = 0; at < lit.size(); at += 32) {
    const std::size_t n = std::min<std::size_t>(32, lit.size() - at);
    stream.push_back(static_cast<std::uint8_t>(n - 1));
    stream.insert(stream.end(), lit.begin() + static_cast<long>(at), lit.begin() + static_cast<long>(at + n));
  }
  stream.insert(stream.end(), {static_cast<std::uint8_t>((3 << 5) | (299 >> 8)), static_cast<std::uint8_t>(299 & 0xff)});
  Bytes expect = lit;
  expect.insert(expect.end(), lit.begin(), lit.begin() + 5);
  EXPECT_EQ(decompress_ok(stream, expect.size()), expect);
}

lzf::DecodeResult decode(const Bytes& s, std::size_t out_size) {
  Bytes out(out_size);
  return lzf::decompress(s, out);
}

TEST(Lzf, RejectsCorruptStreams) {
  // Reference before the start of the output.
  lzf::DecodeResult r = decode({1 << 5, 0}, 10);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error_at, 0u);
  EXPECT_NE(std::string(r.what).find("before the start"), std::string::npos);
  r = decode({1, 'a', 'b', 1 << 5, 2}, 10);  // distance 3 with only 2 bytes written
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error_at, 3u);
  EXPECT_EQ(r.written, 2u);
  // Truncated literal run, truncated references (short and long form).
  for (const Bytes& s : {Bytes{5, 'a'}, Bytes{0, 'a', 1 << 5}, Bytes{0, 'a', 7 << 5}, Bytes{0, 'a', 7 << 5, 4}}) {
    r = decode(s, 100);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(std::string(r.what).find("truncated"), std::string::npos);
  }
  // Output overrun: a literal run or a reference longer than the space left.
  r = decode({2, 'a', 'b', 'c'}, 2);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(std::string(r.what).find("overrun"), std::string::npos);
  r = decode({0, 'a', 7 << 5, 200, 0}, 100);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error_at, 2u);
  EXPECT_NE(std::string(r.what).find("overrun"), std::string::npos);
  // A valid stream that decodes to fewer bytes than the buffer: ok, and says how many.
  r = decode({2, 'a', 'b', 'c'}, 10);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.written, 3u);
}

TEST(Lzf, RandomGarbageNeverEscapesTheBuffers) {
  std::mt19937 rng(7);
  for (int t = 0; t < 2000; ++t) {
    const Bytes s = random_bytes(1 + rng() % 200, rng());
    const std::size_t cap = rng() % 400;
    Bytes out(cap + 16, 0xAB);  // guard bytes after the part given to the decoder
    const lzf::DecodeResult r = lzf::decompress(s, std::span<std::uint8_t>(out.data(), cap));
    EXPECT_LE(r.written, cap);
    for (std::size_t i = cap; i < out.size(); ++i) ASSERT_EQ(out[i], 0xAB);
    if (!r.ok) { EXPECT_LT(r.error_at, s.size()); }
  }
}

}  // namespace
}  // namespace cleanpath
