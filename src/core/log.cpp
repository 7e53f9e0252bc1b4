#include "cleanpath/core/log.hpp"

#include <atomic>
#include <cstdio>
#include <mutex>

#include "cleanpath/core/error.hpp"

namespace cleanpath::log {
namespace {
std::atomic<Level> g_level{Level::normal};
std::mutex g_mutex;
bool g_defer = false;                // guarded by g_mutex
std::vector<std::string> g_pending;  // held warnings, guarded by g_mutex

void emit_locked(const char* prefix, const std::string& message) {
  std::fprintf(stderr, "cleanpath: %s%s\n", prefix, printable(message).c_str());
}
void emit(const char* prefix, const std::string& message) {
  std::lock_guard lock(g_mutex);
  emit_locked(prefix, message);
}
}  // namespace

void set_level(Level l) { g_level = l; }
Level level() { return g_level; }

void write_warning(const std::string& m) {
  std::lock_guard lock(g_mutex);
  if (g_defer) {
    g_pending.push_back(m);
  } else if (g_level >= Level::normal) {
    emit_locked("warning: ", m);
  }
}
void write_info(const std::string& m) { emit("", m); }
void write_debug(const std::string& m) { emit("", m); }

void defer_warnings(bool on) {
  std::lock_guard lock(g_mutex);
  g_defer = on;
}

void flush_warnings() {
  std::lock_guard lock(g_mutex);
  if (g_level >= Level::normal)
    for (const std::string& m : g_pending) emit_locked("warning: ", m);
  g_pending.clear();
}

std::vector<std::string> take_warnings() {
  std::lock_guard lock(g_mutex);
  std::vector<std::string> out;
  out.swap(g_pending);
  return out;
}

}  // namespace cleanpath::log
