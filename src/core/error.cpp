#include "cleanpath/core/error.hpp"

#include <fmt/format.h>

namespace cleanpath {
namespace {
std::string compose(const std::string& file, const std::string& message, const Location& where) {
  std::string out = file.empty() ? message : fmt::format("{}: {}", file, message);
  switch (where.kind) {
    case Location::Kind::none: break;
    case Location::Kind::line: out += fmt::format(" (at line {})", where.value); break;
    case Location::Kind::byte: out += fmt::format(" (at byte {})", where.value); break;
    case Location::Kind::key: out += fmt::format(" (at key '{}')", where.key); break;
  }
  return out;
}
}  // namespace

Error::Error(const std::string& message) : std::runtime_error(message), message_(message) {}

Error::Error(const std::filesystem::path& file, const std::string& message, Location where)
    : std::runtime_error(compose(file.string(), message, where)),
      file_(file.string()),
      message_(message),
      where_(std::move(where)) {}

void fail(const std::filesystem::path& file, const std::string& message, Location where) {
  throw Error(file, message, std::move(where));
}
void fail(const std::string& message) { throw Error(message); }

}  // namespace cleanpath
