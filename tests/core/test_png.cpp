// core/png: the PNG writer, checked by an independent decoder (zlib inflate + the spec's unfilter).
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/png.hpp"

using namespace cleanpath;

namespace {

std::uint32_t be32(const std::vector<std::uint8_t>& b, std::size_t at) {
  return (std::uint32_t{b[at]} << 24) | (std::uint32_t{b[at + 1]} << 16) | (std::uint32_t{b[at + 2]} << 8) |
         std::uint32_t{b[at + 3]};
}

struct Decoded {
  std::uint32_t width = 0, height = 0;
  int depth = 0, type = 0;
  std::vector<std::uint8_t> pixels;  // packed rows
  std::vector<int> filters;          // the filter byte of each row
  std::vector<std::string> chunks;
};

int paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

/// A strict decoder of what encode_png writes: signature, chunk CRCs, IHDR, one zlib stream.
Decoded decode(const std::vector<std::uint8_t>& png) {
  Decoded d;
  const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  EXPECT_TRUE(png.size() > 8 && std::equal(sig, sig + 8, png.begin()));
  std::vector<std::uint8_t> idat;
  std::size_t at = 8;
  while (at + 12 <= png.size()) {
    const std::uint32_t len = be32(png, at);
    const std::string type(png.begin() + static_cast<std::ptrdiff_t>(at + 4), png.begin() + static_cast<std::ptrdiff_t>(at + 8));
    EXPECT_LE(at + 12 + len, png.size());
    const uLong crc = crc32(crc32(0L, Z_NULL, 0), png.data() + at + 4, len + 4);
    EXPECT_EQ(be32(png, at + 8 + len), static_cast<std::uint32_t>(crc)) << type;
    d.chunks.push_back(type);
    const std::uint8_t* data = png.data() + at + 8;
    if (type == "IHDR") {
      EXPECT_EQ(len, 13u);
      const std::vector<std::uint8_t> h(data, data + 13);
      d.width = be32(h, 0), d.height = be32(h, 4), d.depth = h[8], d.type = h[9];
      EXPECT_EQ(h[10], 0);  // deflate
      EXPECT_EQ(h[11], 0);  // adaptive filtering
      EXPECT_EQ(h[12], 0);  // no interlace
    } else if (type == "IDAT") {
      idat.insert(idat.end(), data, data + len);
    }
    at += 12 + len;
  }
  EXPECT_EQ(at, png.size());
  const int ch = d.type == 0 ? 1 : d.type == 2 ? 3 : d.type == 6 ? 4 : 0;
  const std::size_t row = std::size_t{d.width} * static_cast<std::size_t>(ch);
  std::vector<std::uint8_t> raw(std::size_t{d.height} * (row + 1));
  uLongf n = raw.size();
  EXPECT_EQ(uncompress(raw.data(), &n, idat.data(), static_cast<uLong>(idat.size())), Z_OK);
  EXPECT_EQ(n, raw.size());
  d.pixels.assign(std::size_t{d.height} * row, 0);
  const auto bpp = static_cast<std::size_t>(ch);
  for (std::size_t y = 0; y < d.height; ++y) {
    const int f = raw[y * (row + 1)];
    d.filters.push_back(f);
    const std::uint8_t* in = raw.data() + y * (row + 1) + 1;
    std::uint8_t* out = d.pixels.data() + y * row;
    const std::uint8_t* up = y > 0 ? out - row : nullptr;
    for (std::size_t i = 0; i < row; ++i) {
      const int a = i >= bpp ? out[i - bpp] : 0, b = up ? up[i] : 0, c = (up && i >= bpp) ? up[i - bpp] : 0;
      const int pred = f == 0 ? 0 : f == 1 ? a : f == 2 ? b : f == 3 ? (a + b) / 2 : paeth(a, b, c);
      EXPECT_LE(f, 4);
      out[i] = static_cast<std::uint8_t>(in[i] + pred);
    }
  }
  return d;
}

}  // namespace

TEST(Png, RoundTripsEveryChannelCountWithAPaddedStride) {
  std::mt19937 rng(7);
  for (int ch : {1, 3, 4})
    for (int w : {1, 2, 7, 64}) {
      const int h = 5 + w % 3;
      const std::size_t stride = static_cast<std::size_t>(w * ch) + 3;  // padded rows
      std::vector<std::uint8_t> px(stride * static_cast<std::size_t>(h), 0xee);
      // Smooth gradients, flat areas and noise: every filter is the cheapest somewhere.
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w * ch; ++x) {
          const int v = y < 2 ? 40 : y < 4 ? (x * 3 + y * 5) : static_cast<int>(rng() & 0xff);
          px[static_cast<std::size_t>(y) * stride + static_cast<std::size_t>(x)] = static_cast<std::uint8_t>(v);
        }
      const auto png = encode_png(px.data(), w, h, ch, stride);
      const Decoded d = decode(png);
      EXPECT_EQ(d.width, static_cast<std::uint32_t>(w));
      EXPECT_EQ(d.height, static_cast<std::uint32_t>(h));
      EXPECT_EQ(d.depth, 8);
      EXPECT_EQ(d.type, ch == 1 ? 0 : ch == 3 ? 2 : 6);
      EXPECT_EQ(d.chunks, (std::vector<std::string>{"IHDR", "IDAT", "IEND"}));
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w * ch; ++x)
          ASSERT_EQ(d.pixels[static_cast<std::size_t>(y * w * ch + x)],
                    px[static_cast<std::size_t>(y) * stride + static_cast<std::size_t>(x)])
              << "channels " << ch << " width " << w << " at " << x << "," << y;
      EXPECT_EQ(png, encode_png(px.data(), w, h, ch, stride)) << "same pixels, same bytes";
    }
}

TEST(Png, ChoosesFiltersAndCompresses) {
  // A horizontal gradient repeated down the rows: Up (2) predicts rows after the first exactly.
  const int w = 300, h = 200;
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w * h * 3));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w * 3; ++x) px[static_cast<std::size_t>(y * w * 3 + x)] = static_cast<std::uint8_t>(x * 7);
  const auto png = encode_png(px.data(), w, h, 3, static_cast<std::size_t>(w) * 3);
  const Decoded d = decode(png);
  EXPECT_EQ(d.pixels, px);
  for (int y = 1; y < h; ++y) EXPECT_EQ(d.filters[static_cast<std::size_t>(y)], 2) << y;
  EXPECT_LT(png.size(), px.size() / 50) << "compressed";
}

TEST(Png, BadSizesAreErrors) {
  const std::uint8_t px[12] = {};
  EXPECT_THROW(encode_png(px, 0, 1, 3, 3), Error);
  EXPECT_THROW(encode_png(px, 1, -1, 3, 3), Error);
  EXPECT_THROW(encode_png(px, 1, 1, 2, 2), Error);
  EXPECT_THROW(encode_png(px, 4, 1, 3, 6), Error) << "stride shorter than a row";
}
