#pragma once
// PNG encoding of 8-bit images (preview.png, unfolded.png), on zlib.
//
// Why not OpenCV's imgcodecs: on Debian 12 it links 139 shared libraries (GDAL, poppler, x265,
// OpenEXR, ...) that every cleanpath process loaded at start-up for two PNG writes: ~40 MB of
// resident memory and ~0.1 s per command. This writer needs zlib only.
//
// Output: colour type 0 (grey), 2 (RGB) or 6 (RGBA), bit depth 8, no interlace, each row filtered
// with the PNG filter of least sum of absolute values (libpng's heuristic), deflate level 6. Same
// pixels, same bytes (for a given zlib).
#include <cstddef>
#include <cstdint>
#include <vector>

namespace cleanpath {

/// Encodes width x height pixels of `channels` (1 grey, 3 RGB, 4 RGBA) bytes each; row y starts at
/// pixels + y * stride. Throws cleanpath::Error on a bad size or a zlib failure.
std::vector<std::uint8_t> encode_png(const std::uint8_t* pixels, int width, int height, int channels,
                                     std::size_t stride);

}  // namespace cleanpath
