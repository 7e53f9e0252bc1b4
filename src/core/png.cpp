// PNG (ISO/IEC 15948) writer on zlib. See png.hpp.

#include "cleanpath/core/png.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <limits>
#include <string>

#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace {

void put32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>(v >> s));
}

/// One chunk: length, type, data, CRC-32 of type + data.
void chunk(std::vector<std::uint8_t>& out, const char (&type)[5], const std::uint8_t* data, std::size_t n) {
  if (n > 0x7fffffffu) fail("PNG: chunk too large");
  put32(out, static_cast<std::uint32_t>(n));
  const std::size_t at = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data, data + n);
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32(crc, out.data() + at, static_cast<uInt>(n + 4));
  put32(out, static_cast<std::uint32_t>(crc));
}

/// Paeth predictor (PNG spec 9.4).
inline int paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

}  // namespace

std::vector<std::uint8_t> encode_png(const std::uint8_t* pixels, int width, int height, int channels,
                                     std::size_t stride) {
  if (width <= 0 || height <= 0 || (channels != 1 && channels != 3 && channels != 4))
    fail("PNG: bad image " + std::to_string(width) + " x " + std::to_string(height) + " x " +
         std::to_string(channels));
  const std::size_t bpp = static_cast<std::size_t>(channels);
  const std::size_t row = static_cast<std::size_t>(width) * bpp;
  if (stride < row) fail("PNG: row stride shorter than a row");
  const auto h = static_cast<std::size_t>(height);

  // Filtered scanlines: a filter byte, then the row. Per row the filter of least sum of |signed
  // byte| (PNG spec 12.8's recommendation, as libpng).
  // Rows are independent (each reads only its own and the previous row's pixels): filtered in
  // parallel into their fixed places, the same bytes whatever the thread count.
  std::vector<std::uint8_t> raw(h * (row + 1));
  const std::vector<std::uint8_t> zero(row, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, h, 16), [&](const tbb::blocked_range<std::size_t>& rows) {
    std::array<std::vector<std::uint8_t>, 5> cand;
    for (auto& c : cand) c.resize(row);
    for (std::size_t y = rows.begin(); y < rows.end(); ++y) {
      const std::uint8_t* cur = pixels + y * stride;
      const std::uint8_t* up = y == 0 ? zero.data() : pixels + (y - 1) * stride;
      std::size_t best = 0;
      std::uint64_t best_cost = std::numeric_limits<std::uint64_t>::max();
      for (std::size_t f = 0; f < 5; ++f) {
        std::uint8_t* o = cand[f].data();
        std::uint64_t cost = 0;
        for (std::size_t i = 0; i < row; ++i) {
          const int a = i >= bpp ? cur[i - bpp] : 0, b = up[i], c = i >= bpp ? up[i - bpp] : 0;
          int pred = 0;
          switch (f) {
            case 1: pred = a; break;
            case 2: pred = b; break;
            case 3: pred = (a + b) / 2; break;
            case 4: pred = paeth(a, b, c); break;
            default: break;
          }
          o[i] = static_cast<std::uint8_t>(cur[i] - pred);
          cost += static_cast<std::uint64_t>(std::abs(static_cast<int>(static_cast<std::int8_t>(o[i]))));
        }
        if (cost < best_cost) best_cost = cost, best = f;
      }
      std::uint8_t* dst = raw.data() + y * (row + 1);
      dst[0] = static_cast<std::uint8_t>(best);
      std::copy(cand[best].begin(), cand[best].end(), dst + 1);
    }
  });

  uLongf zlen = compressBound(static_cast<uLong>(raw.size()));
  std::vector<std::uint8_t> z(zlen);
  if (compress2(z.data(), &zlen, raw.data(), static_cast<uLong>(raw.size()), 6) != Z_OK)
    fail("PNG: zlib compression failed");
  z.resize(zlen);

  std::vector<std::uint8_t> out{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<std::uint8_t> ihdr;
  put32(ihdr, static_cast<std::uint32_t>(width));
  put32(ihdr, static_cast<std::uint32_t>(height));
  const std::uint8_t type = channels == 1 ? 0 : channels == 3 ? 2 : 6;
  ihdr.insert(ihdr.end(), {8, type, 0, 0, 0});  // depth 8, deflate, adaptive filtering, no interlace
  chunk(out, "IHDR", ihdr.data(), ihdr.size());
  chunk(out, "IDAT", z.data(), z.size());
  chunk(out, "IEND", nullptr, 0);
  return out;
}

}  // namespace cleanpath
