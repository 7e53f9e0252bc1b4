#include "cleanpath/core/log.hpp"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace cleanpath::log {
namespace {
std::atomic<Level> g_level{Level::normal};
std::mutex g_mutex;
void emit(const char* prefix, const std::string& message) {
  std::lock_guard lock(g_mutex);
  std::fprintf(stderr, "cleanpath: %s%s\n", prefix, message.c_str());
}
}  // namespace

void set_level(Level l) { g_level = l; }
Level level() { return g_level; }
void write_warning(const std::string& m) { emit("warning: ", m); }
void write_info(const std::string& m) { emit("", m); }
void write_debug(const std::string& m) { emit("", m); }

}  // namespace cleanpath::log
