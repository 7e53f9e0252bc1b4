#include "console.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>

#include "cleanpath/core/progress.hpp"
#include "command.hpp"

namespace cleanpath::cli {

std::string stage_text(const StageStats& st) {
  auto [in, out] = stage_units(st.name);
  if (st.name == "read") in = out = "points";  // the CLI's own row: the scan as read
  return fmt::format("{:<16}{:>9} {:<8} -> {:>9} {:<10}", st.name, st.points_in, in, st.points_out, out);
}

std::string stage_heading() {
  return fmt::format("{:<16}{:>9} {:<8}    {:>9} {:<10}  {:>8}", "stage", "in", "", "out", "", "time");
}

StageConsole::StageConsole()
    : quiet_(globals().quiet), tty_(!globals().quiet && ::isatty(STDOUT_FILENO) == 1) {
  if (tty_) thread_ = std::thread([this] { tick(); });
}

StageConsole::~StageConsole() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
    clear_locked();
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void StageConsole::clear_locked() {
  if (!drawn_) return;
  std::fputs("\r\033[K", stdout);
  std::fflush(stdout);
  drawn_ = false;
}

void StageConsole::line(const std::string& text) {
  if (quiet_) return;
  std::lock_guard lock(mutex_);
  clear_locked();
  std::fputs(text.c_str(), stdout);
  std::fputc('\n', stdout);
  std::fflush(stdout);  // a pipe or a log is block-buffered: each line leaves as its stage ends
}

void StageConsole::stage(const StageStats& st) {
  if (quiet_) return;
  if (!heading_done_) {
    heading_done_ = true;
    line(stage_heading());
  }
  line(fmt::format("{}  {:>6.2f} s", stage_text(st), st.seconds));
}

void StageConsole::begin(const std::string& stage) {
  std::lock_guard lock(mutex_);
  label_ = stage;
  since_ = std::chrono::steady_clock::now();
}

void StageConsole::idle() {
  std::lock_guard lock(mutex_);
  label_.clear();
  clear_locked();
}

StageEvents StageConsole::events() {
  StageEvents e;
  e.begin = [this](const std::string& s) { begin(s); };
  e.end = [this](const StageStats& st) { stage(st); };
  return e;
}

void StageConsole::tick() {
  // An indeterminate bar (a stage does not know its fraction done) with the stage's running time,
  // redrawn five times a second once the stage has run for a second; a stage's own progress (the
  // outlier removal's percentage on stderr) is left alone.
  using namespace std::chrono_literals;
  std::unique_lock lock(mutex_);
  int frame = 0;
  while (!stop_) {
    cv_.wait_for(lock, 200ms);
    if (stop_) break;
    if (label_.empty() || Progress::active()) {
      clear_locked();
      continue;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - since_).count();
    if (s < 1.0) continue;
    constexpr int kWidth = 24, kBlock = 6;
    const int pos = frame++ % (2 * (kWidth - kBlock));
    const int at = pos < kWidth - kBlock ? pos : 2 * (kWidth - kBlock) - pos;
    std::string bar(kWidth, ' ');
    for (int i = 0; i < kBlock; ++i) bar[static_cast<std::size_t>(at + i)] = '=';
    std::fputs(fmt::format("\r\033[K{:<16}[{}] {:.1f} s", label_, bar, s).c_str(), stdout);
    std::fflush(stdout);
    drawn_ = true;
  }
}

}  // namespace cleanpath::cli
