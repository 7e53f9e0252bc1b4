#pragma once
// Helpers every test may use: the shared data folder (../shared, skipped when absent), temporary
// directories, and running the cleanpath CLI as a user would.

#include <gtest/gtest.h>

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

// 1 in an AddressSanitizer build, gcc (__SANITIZE_ADDRESS__) or clang (__has_feature).
#if defined(__SANITIZE_ADDRESS__)
#define CLEANPATH_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CLEANPATH_UNDER_ASAN 1
#endif
#endif
#ifndef CLEANPATH_UNDER_ASAN
#define CLEANPATH_UNDER_ASAN 0
#endif

namespace cleanpath::test {

/// The folder set by the CMake cache variable CLEANPATH_SHARED_DIR (or the environment variable of
/// the same name, which wins).
std::filesystem::path shared_dir();
/// shared_dir()/rel, or an empty path when it does not exist.
std::filesystem::path shared_file(const std::string& rel);

/// A fresh empty directory, removed on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }
  /// Names of the entries in the directory (sorted), to check nothing was left behind.
  std::vector<std::string> entries() const;

 private:
  std::filesystem::path path_;
};

struct CliResult {
  int exit_code = -1;
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};
/// Runs the built cleanpath binary with `args` (no shell), capturing stdout and stderr.
CliResult run_cli(const std::vector<std::string>& args);

/// Starts the built cleanpath binary with `args` without waiting: stdin /dev/null, stdout into `out`
/// (empty: /dev/null), stderr into `err`. Returns the pid, or -1 when it cannot be started.
pid_t spawn_cli(const std::vector<std::string>& args, const std::filesystem::path& out,
                const std::filesystem::path& err);

/// Writes bytes to a file (for crafting bad inputs).
void write_bytes(const std::filesystem::path& path, const std::string& bytes);
std::string read_bytes(const std::filesystem::path& path);

/// The demo's sample cell (cmd_demo.cpp): its part-to-robot transform as a calib.yaml, for a scan
/// synthesised in the shape frame (`synth radome --pose identity`); the demo's own calibration is
/// this one plus 0.04 mm of fitted noise.
inline constexpr const char* kSampleCellCalibration =
    "scan_to_robot:\n"
    "  - [-0.999999, 0.00101104, 0.000331104, 2200]\n"
    "  - [-0.00101122, -1, 0.000034034, -0.0950298]\n"
    "  - [0.000331193, 0.000033379, 1, 25.4204]\n"
    "  - [0, 0, 0, 1]\n"
    "rms_mm: 0.04\n";

}  // namespace cleanpath::test

/// Skips the test with a message when the shared file is absent (a user's clone).
#define CLEANPATH_REQUIRE_SHARED(var, rel)                                                    \
  const std::filesystem::path var = ::cleanpath::test::shared_file(rel);                     \
  if (var.empty()) GTEST_SKIP() << "shared data '" << (rel) << "' not found under "          \
                                << ::cleanpath::test::shared_dir() << " (set CLEANPATH_SHARED_DIR)"
