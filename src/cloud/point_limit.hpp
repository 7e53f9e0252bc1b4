#pragma once
// The one message of every reader for an input over ReadOptions::max_points (CLI --max-points).
#include <fmt/format.h>

#include <cstdint>
#include <filesystem>
#include <limits>
#include <string_view>

#include "cleanpath/core/error.hpp"

namespace cleanpath {

/// Throws when `count` > `max_points`: "<what> N <things>, more than the limit of M points".
/// `what` says where the count came from ("the header declares", "the file holds more than").
inline void check_point_limit(const std::filesystem::path& file, std::uint64_t count, std::uint64_t max_points,
                              std::string_view what, std::string_view things, Location where = {}) {
  if (count > max_points)
    fail(file,
         fmt::format("{} {} {}, more than the limit of {} points (raise it with --max-points if the "
                     "machine has the memory)",
                     what, count, things, max_points),
         std::move(where));
}

/// The most bytes a reader takes from a pipe or device (MappedFile's max_stream_bytes), which has
/// no size to check a header against: 1 KiB per point of the limit (an ASCII STL facet, the
/// largest record of the supported formats, is about 250 bytes; PLY/PCD records with many
/// properties fit too) plus 1 MiB for headers.
inline std::uint64_t stream_byte_limit(std::uint64_t max_points) {
  constexpr std::uint64_t kPerPoint = 1024, kHeaders = std::uint64_t{1} << 20;
  constexpr std::uint64_t kMax = std::numeric_limits<std::uint64_t>::max();
  return max_points > (kMax - kHeaders) / kPerPoint ? kMax : max_points * kPerPoint + kHeaders;
}

}  // namespace cleanpath
