#pragma once
// Progress of a long stage on stderr: shown only when stderr is a terminal and the log level is
// not quiet; otherwise every call is a no-op. Thread-safe: add() may be called from workers.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

namespace cleanpath {

class Progress {
 public:
  Progress(std::string label, std::uint64_t total);
  ~Progress();  ///< Clears the line.
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void add(std::uint64_t n);
  bool enabled() const { return enabled_; }
  /// Whether some Progress is showing now (the CLI's stage bar then stays away from the terminal).
  static bool active();

 private:
  void draw(std::uint64_t done);
  std::string label_;
  std::uint64_t total_;
  std::atomic<std::uint64_t> done_{0};
  std::atomic<std::int64_t> last_draw_ms_{-1000};
  std::chrono::steady_clock::time_point start_;
  bool enabled_;
};

}  // namespace cleanpath
