#pragma once
// The console of the commands that run the pipeline (issue 19): every stage's line printed and
// flushed as the stage ends (on a pipe or a log too, not only at the end), each number with what it
// counts ("robot   8489 targets -> 8 regions"), and on a terminal a progress bar for a stage that
// runs over a second. -q prints none of it.
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

#include "cleanpath/job/pipeline.hpp"

namespace cleanpath::cli {

/// "verify            8489 targets    ->         0 violations" (no time): a stage table row.
std::string stage_text(const StageStats& st);
/// The heading of the stage rows: what each column is.
std::string stage_heading();

class StageConsole {
 public:
  StageConsole();   ///< Prints nothing yet; the bar (a thread) only when stdout is a terminal and not -q.
  ~StageConsole();  ///< Clears the bar and stops its thread.
  StageConsole(const StageConsole&) = delete;
  StageConsole& operator=(const StageConsole&) = delete;

  /// A line (no newline in `text`), printed at once (flushed) unless -q, clearing the bar first.
  void line(const std::string& text);
  /// A stage row with its time, the heading before the first one.
  void stage(const StageStats& st);
  /// A stage starts: the bar (on a terminal) shows it once it has run for a second.
  void begin(const std::string& stage);
  /// The stage has ended (its line is printed by the caller): no bar until the next begin.
  void idle();
  /// begin -> begin(), end -> stage(): for run_pipeline.
  StageEvents events();

 private:
  void tick();
  void clear_locked();
  bool quiet_ = false, tty_ = false, heading_done_ = false;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false, drawn_ = false;
  std::string label_;  ///< the running stage; empty: none
  std::chrono::steady_clock::time_point since_;
  std::thread thread_;
};

}  // namespace cleanpath::cli
