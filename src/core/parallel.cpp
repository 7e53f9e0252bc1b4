#include "cleanpath/core/parallel.hpp"

#include <tbb/global_control.h>
#include <tbb/info.h>

#include <memory>

namespace cleanpath {
namespace {
std::unique_ptr<tbb::global_control> g_control;
}

void set_thread_count(int n) {
  g_control.reset();
  if (n > 0)
    g_control = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                      static_cast<std::size_t>(n));
}

int thread_count() {
  return static_cast<int>(
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

}  // namespace cleanpath
