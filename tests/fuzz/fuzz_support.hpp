#pragma once
// Shared by the libFuzzer targets of tests/fuzz (built with -DCLEANPATH_FUZZ=ON, clang only; run
// with scripts/fuzz-smoke). The readers map files, so each input is written to one per-process file
// (in /dev/shm when it exists) and read back. A cleanpath::Error is the expected answer to bad
// bytes; anything else (a crash, a sanitizer report, another exception, a broken invariant of the
// result) is a bug that libFuzzer reports with the input that caused it.
#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "cleanpath/cloud/point_cloud.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/log.hpp"

namespace cleanpath::fuzz {

/// File content in a reader's message is quote()d (issue 15): nothing in the raw message (before
/// Error::what()'s printable(), which would hide it) that quote() would escape.
inline void check_message(const Error& e) {
  const std::string& m = e.message();
  const std::string q = quote(m, m.size());
  if (q.size() != m.size() + 2 || q.compare(1, m.size(), m) != 0) {
    std::fprintf(stderr, "fuzz: a control character or bad UTF-8 in the message: %s\n", q.c_str());
    std::abort();
  }
}

/// Writes the input to this process's scratch file with extension `ext` (".ply", ...).
inline std::filesystem::path input_file(const std::uint8_t* data, std::size_t size, const std::string& ext) {
  static const std::filesystem::path dir = [] {
    std::error_code ec;
    return std::filesystem::is_directory("/dev/shm", ec) ? std::filesystem::path("/dev/shm")
                                                         : std::filesystem::temp_directory_path();
  }();
  const std::filesystem::path p = dir / ("cleanpath-fuzz-" + std::to_string(::getpid()) + ext);
  const int fd = ::open(p.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  if (fd < 0) std::abort();
  for (std::size_t done = 0; done < size;) {
    const ssize_t w = ::write(fd, data + done, size - done);
    if (w <= 0) std::abort();
    done += static_cast<std::size_t>(w);
  }
  ::close(fd);
  return p;
}

/// A reader's promise about what it returns: attributes match the points, faces index existing
/// points, no NaN/Inf position survives.
inline void check_cloud(const PointCloud& c) {
  if (!c.consistent()) {
    std::fprintf(stderr, "fuzz: the reader returned an inconsistent cloud\n");
    std::abort();
  }
  for (const auto& p : c.positions)
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) {
      std::fprintf(stderr, "fuzz: the reader returned a non-finite position\n");
      std::abort();
    }
}

/// Runs `f`, accepting a cleanpath::Error as the answer to bad input.
template <typename F>
void run(F&& f) {
  static const bool quiet = [] {
    log::set_level(log::Level::quiet);  // warnings about odd but valid input are not findings
    return true;
  }();
  (void)quiet;
  try {
    f();
  } catch (const Error&) {
  }
}

}  // namespace cleanpath::fuzz
