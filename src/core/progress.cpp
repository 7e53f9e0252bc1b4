#include "cleanpath/core/progress.hpp"

#include <unistd.h>

#include <cstdio>

#include "cleanpath/core/log.hpp"

namespace cleanpath {
namespace {
std::atomic<int> g_active{0};
}

bool Progress::active() { return g_active.load() > 0; }

Progress::Progress(std::string label, std::uint64_t total)
    : label_(std::move(label)),
      total_(total),
      start_(std::chrono::steady_clock::now()),
      enabled_(total > 0 && ::isatty(STDERR_FILENO) == 1 && log::level() != log::Level::quiet) {
  if (enabled_) ++g_active;
}

Progress::~Progress() {
  if (enabled_) {
    std::fprintf(stderr, "\r\033[K");
    --g_active;
  }
}

void Progress::add(std::uint64_t n) {
  if (!enabled_) return;
  const std::uint64_t done = done_.fetch_add(n) + n;
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                      std::chrono::steady_clock::now() - start_).count();
  std::int64_t last = last_draw_ms_.load();
  if (ms - last < 100) return;  // at most ten redraws a second
  if (last_draw_ms_.compare_exchange_strong(last, ms)) draw(done);
}

void Progress::draw(std::uint64_t done) {
  const double pct = 100.0 * static_cast<double>(done) / static_cast<double>(total_);
  std::fprintf(stderr, "\r\033[K%s %5.1f%%", label_.c_str(), pct > 100.0 ? 100.0 : pct);
  std::fflush(stderr);
}

}  // namespace cleanpath
