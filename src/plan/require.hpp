#pragma once
// Internal to plan/: the one range check of the plan stage's parameter validation (plan.* and
// the process model's keys), so every message reads "KEY = VALUE is out of range: WHAT".
#include <fmt/format.h>

#include "cleanpath/core/error.hpp"

namespace cleanpath::plan_detail {

inline void require(bool ok, const char* key, double value, const char* what) {
  if (!ok) throw Error(fmt::format("{} = {} is out of range: {}", key, value, what));
}

}  // namespace cleanpath::plan_detail
