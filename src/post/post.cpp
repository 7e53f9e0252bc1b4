// post_program: the one interface of the dialect writers (post/program.hpp); each dialect is one
// file (rapid.cpp, krl.cpp, urscript.cpp, csv.cpp).
#include <fmt/format.h>

#include "cleanpath/core/error.hpp"
#include "cleanpath/post/csv.hpp"
#include "cleanpath/post/krl.hpp"
#include "cleanpath/post/program.hpp"
#include "cleanpath/post/rapid.hpp"
#include "cleanpath/post/urscript.hpp"

namespace cleanpath {

std::string rapid_target_name(std::size_t routine, std::size_t index) {
  return fmt::format("p{}_{}", routine + 1, index + 1);
}

std::vector<std::string> post_dialects() { return {"rapid", "krl", "urscript", "csv"}; }

std::vector<PostFile> post_program(const Program& program, const std::string& dialect) {
  if (dialect == "rapid") return write_rapid(program);
  if (dialect == "krl") return write_krl(program);
  if (dialect == "urscript") return {write_urscript(program)};
  if (dialect == "csv") return {write_csv(program)};
  fail(fmt::format("unknown post dialect '{}' (dialects: {})", dialect, fmt::join(post_dialects(), ", ")));
}

}  // namespace cleanpath
