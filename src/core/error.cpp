#include "cleanpath/core/error.hpp"

#include <fmt/format.h>

namespace cleanpath {

std::string printable(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\t') {
      out += ' ';
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c < 0x20 || c == 0x7f) {
      out += fmt::format("\\x{:02x}", c);
    } else if (c == 0xc2 && i + 1 < text.size() && static_cast<unsigned char>(text[i + 1]) >= 0x80 &&
               static_cast<unsigned char>(text[i + 1]) <= 0x9f) {
      out += fmt::format("\\u{:04x}", static_cast<unsigned char>(text[++i]));  // C1 control, e.g. CSI
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

namespace {
std::string compose(const std::string& file, const std::string& message, const Location& where) {
  std::string out = printable(file.empty() ? message : fmt::format("{}: {}", file, message));
  switch (where.kind) {
    case Location::Kind::none: break;
    case Location::Kind::line: out += fmt::format(" (at line {})", where.value); break;
    case Location::Kind::byte: out += fmt::format(" (at byte {})", where.value); break;
    case Location::Kind::key: out += fmt::format(" (at key '{}')", printable(where.key)); break;
  }
  return out;
}
}  // namespace

Error::Error(const std::string& message) : std::runtime_error(printable(message)), message_(message) {}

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
