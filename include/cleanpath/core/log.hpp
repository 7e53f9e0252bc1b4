#pragma once
// Messages to the user, on stderr. Levels: quiet (errors only), normal (warnings + results),
// verbose (-v, adds stage details). Stages call these; the CLI sets the level once.

#include <fmt/format.h>

#include <string>

namespace cleanpath::log {

enum class Level { quiet = 0, normal = 1, verbose = 2 };

void set_level(Level level);
Level level();

void write_warning(const std::string& message);
void write_info(const std::string& message);
void write_debug(const std::string& message);

template <typename... Args>
void warn(fmt::format_string<Args...> f, Args&&... args) {
  if (level() >= Level::normal) write_warning(fmt::format(f, std::forward<Args>(args)...));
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
