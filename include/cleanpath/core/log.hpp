#pragma once
// Messages to the user, on stderr. Levels: quiet (errors only), normal (warnings + results),
// verbose (-v, adds stage details). Stages call these; the CLI sets the level once.
//
// Warnings can be held back (defer_warnings): the CLI holds them while a command runs and prints
// them when it ends, or folds them into the one error line when it fails (a units warning followed
// by an error must not make two lines). Every line is printable() (no control characters).

#include <fmt/format.h>

#include <string>
#include <vector>

namespace cleanpath::log {

enum class Level { quiet = 0, normal = 1, verbose = 2 };

void set_level(Level level);
Level level();

void write_warning(const std::string& message);
void write_info(const std::string& message);
void write_debug(const std::string& message);

/// From now on, warnings are held until flush_warnings() or take_warnings() (or printed at once
/// again with `false`).
void defer_warnings(bool on);
/// Prints the held warnings (unless quiet) and forgets them.
void flush_warnings();
/// Hands over the held warnings (printed by nobody), e.g. to fold them into an error line.
std::vector<std::string> take_warnings();

template <typename... Args>
void warn(fmt::format_string<Args...> f, Args&&... args) {
  // Formatted even when quiet: a held warning explains a later error.
  write_warning(fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void info(fmt::format_string<Args...> f, Args&&... args) {
  if (level() >= Level::normal) write_info(fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void debug(fmt::format_string<Args...> f, Args&&... args) {
  if (level() >= Level::verbose) write_debug(fmt::format(f, std::forward<Args>(args)...));
}

}  // namespace cleanpath::log
