// LZF compressor and strict decompressor (format in lzf.hpp).
#include "cloud/lzf.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cstring>

#include "cleanpath/core/parallel.hpp"

namespace cleanpath::lzf {
namespace {

constexpr std::size_t kMaxLiteral = 32;    // c < 32 codes 1..32 literal bytes
constexpr std::size_t kMinMatch = 3;       // L = 1 codes 3 bytes
constexpr std::size_t kMaxMatch = 264;     // L = 7 + 255, plus 2
constexpr std::size_t kMaxDistance = 8192; // 13 bits, plus 1
constexpr int kHashBits = 14;
constexpr std::size_t kChunk = std::size_t{1} << 20;
constexpr std::size_t kMaxSkip = 16;

inline std::uint32_t load3(const std::uint8_t* p) {
  return std::uint32_t{p[0]} | (std::uint32_t{p[1]} << 8) | (std::uint32_t{p[2]} << 16);
}
inline std::uint32_t hash3(std::uint32_t v) {
  return (v * 2654435761u) >> (32 - kHashBits);
}
inline std::uint64_t load8(const std::uint8_t* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

// Length of the common prefix of a and b (a < b), at least kMinMatch (already checked), at most
// max_len; b + max_len is inside the input.
inline std::size_t match_length(const std::uint8_t* a, const std::uint8_t* b, std::size_t max_len) {
  std::size_t len = kMinMatch;
  while (len + 8 <= max_len) {
    const std::uint64_t x = load8(a + len) ^ load8(b + len);
    if (x != 0) return len + static_cast<std::size_t>(__builtin_ctzll(x)) / 8;
    len += 8;
  }
  while (len < max_len && a[len] == b[len]) ++len;
  return len;
}

}  // namespace

std::size_t compress(std::span<const std::uint8_t> in, std::span<std::uint8_t> out) {
  const std::size_t n = in.size();
  if (n == 0) return 0;
  const std::uint8_t* src = in.data();
  std::uint8_t* op = out.data();
  // Positions + 1 of the last occurrence of each 3-byte hash (0 = none).
  std::vector<std::uint32_t> table(std::size_t{1} << kHashBits, 0);

  std::uint8_t* ctrl = op++;  // control byte of the open literal run
  std::size_t lit = 0;
  std::size_t i = 0;
  auto emit_literal = [&](std::uint8_t b) {
    *op++ = b;
    if (++lit == kMaxLiteral) {
      *ctrl = static_cast<std::uint8_t>(kMaxLiteral - 1);
      ctrl = op++;
      lit = 0;
    }
  };

  std::size_t misses = 0;  // positions tried since the last match
  while (i + kMinMatch <= n) {
    const std::uint32_t v = load3(src + i);
    const std::uint32_t h = hash3(v);
    const std::size_t cand = table[h];
    table[h] = static_cast<std::uint32_t>(i + 1);
    if (cand != 0) {
      const std::size_t r = cand - 1;
      const std::size_t dist = i - r;
      if (dist <= kMaxDistance && load3(src + r) == v) {
        const std::size_t len = match_length(src + r, src + i, std::min(kMaxMatch, n - i));
        if (lit > 0)
          *ctrl = static_cast<std::uint8_t>(lit - 1);
        else
          --op;  // no literal before this reference: drop the reserved control byte
        const std::size_t l = len - 2;
        const std::size_t d = dist - 1;
        if (l < 7) {
          *op++ = static_cast<std::uint8_t>((l << 5) | (d >> 8));
        } else {
          *op++ = static_cast<std::uint8_t>((7 << 5) | (d >> 8));
          *op++ = static_cast<std::uint8_t>(l - 7);
        }
        *op++ = static_cast<std::uint8_t>(d & 0xff);
        // Remember every position of the match, so later data finds references within the window.
        for (std::size_t p = i + 1; p < i + len; ++p)
          if (p + kMinMatch <= n) table[hash3(load3(src + p))] = static_cast<std::uint32_t>(p + 1);
        i += len;
        ctrl = op++;
        lit = 0;
        misses = 0;
        continue;
      }
    }
    // No match here: copy a literal, and after a long miss streak skip hashing a few positions
    // (step 1 for the first 32 misses, growing to at most kMaxSkip).
    const std::size_t step = std::min(kMaxSkip, 1 + (misses++ >> 5));
    const std::size_t stop = std::min(n, i + step);
    while (i < stop) emit_literal(src[i++]);
  }
  while (i < n) emit_literal(src[i++]);
  if (lit > 0)
    *ctrl = static_cast<std::uint8_t>(lit - 1);
  else
    --op;
  return static_cast<std::size_t>(op - out.data());
}

std::size_t chunks_bound(std::size_t n) {
  if (n == 0) return 0;
  const std::size_t full = (n - 1) / kChunk;  // chunks before the last
  return full * compress_bound(kChunk) + compress_bound(n - full * kChunk);
}

std::vector<std::span<const std::uint8_t>> compress_chunks(std::span<const std::uint8_t> in,
                                                           std::span<std::uint8_t> scratch) {
  const std::size_t chunks = chunk_count(in.size(), kChunk);
  std::vector<std::span<const std::uint8_t>> parts(chunks);
  tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t c) {
    const std::size_t b = c * kChunk;
    const std::size_t e = std::min(in.size(), b + kChunk);
    const std::span<std::uint8_t> room = scratch.subspan(c * compress_bound(kChunk), compress_bound(e - b));
    parts[c] = room.first(compress(in.subspan(b, e - b), room));
  });
  return parts;
}

std::vector<std::uint8_t> compress_chunked(std::span<const std::uint8_t> in) {
  std::vector<std::uint8_t> scratch(chunks_bound(in.size()));
  std::vector<std::uint8_t> out;
  for (const auto& p : compress_chunks(in, scratch)) out.insert(out.end(), p.begin(), p.end());
  return out;
}

DecodeResult decompress(std::span<const std::uint8_t> in, std::span<std::uint8_t> out) {
  const std::uint8_t* const ip0 = in.data();
  const std::uint8_t* ip = ip0;
  const std::uint8_t* const ip_end = ip0 + in.size();
  std::uint8_t* const op0 = out.data();
  std::uint8_t* op = op0;
  std::uint8_t* const op_end = op0 + out.size();
  DecodeResult res;
  auto bad = [&](const std::uint8_t* item, const char* what) {
    res.ok = false;
    res.written = static_cast<std::size_t>(op - op0);
    res.error_at = static_cast<std::size_t>(item - ip0);
    res.what = what;
    return res;
  };

  while (ip < ip_end) {
    const std::uint8_t* const item = ip;
    const std::size_t c = *ip++;
    if (c < 32) {
      const std::size_t len = c + 1;
      if (static_cast<std::size_t>(ip_end - ip) < len) return bad(item, "literal run truncated by the end of the stream");
      if (static_cast<std::size_t>(op_end - op) < len) return bad(item, "output overrun (literal run past the expected size)");
      if (ip_end - ip >= 32 && op_end - op >= 32)
        std::memcpy(op, ip, 32);  // fixed-size copy is faster; the excess is overwritten later
      else
        std::memcpy(op, ip, len);
      op += len;
      ip += len;
      continue;
    }
    std::size_t len = c >> 5;
    if (ip >= ip_end) return bad(item, "back-reference truncated by the end of the stream");
    if (len == 7) {
      len += *ip++;
      if (ip >= ip_end) return bad(item, "back-reference truncated by the end of the stream");
    }
    const std::size_t dist = (((c & 31u) << 8) | *ip++) + 1;
    len += 2;
    if (dist > static_cast<std::size_t>(op - op0)) return bad(item, "back-reference before the start of the output");
    if (static_cast<std::size_t>(op_end - op) < len) return bad(item, "output overrun (back-reference past the expected size)");
    const std::uint8_t* ref = op - dist;
    if (dist >= 8 && static_cast<std::size_t>(op_end - op) >= len + 8) {
      // 8-byte steps: each step reads bytes at least 8 behind what it writes, so they are final.
      for (std::size_t k = 0; k < len; k += 8) std::memcpy(op + k, ref + k, 8);
    } else {
      for (std::size_t k = 0; k < len; ++k) op[k] = ref[k];
    }
    op += len;
  }
  res.ok = true;
  res.written = static_cast<std::size_t>(op - op0);
  return res;
}

}  // namespace cleanpath::lzf
