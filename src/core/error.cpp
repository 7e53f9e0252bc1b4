#include "cleanpath/core/error.hpp"

#include <fmt/format.h>

namespace cleanpath {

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

namespace {
/// Length of the well-formed UTF-8 sequence at the start of `s` (1..4), or 0 when it is not one
/// (a stray continuation byte, an overlong form, a surrogate, beyond U+10FFFF, cut short).
std::size_t utf8_length(std::string_view s) {
  const auto b = [&](std::size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned char c = b(0);
  std::size_t n = 0;
  std::uint32_t cp = 0;
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
    cp = c & 0x1Fu;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    cp = c & 0x0Fu;
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    cp = c & 0x07u;
  } else {
    return 0;
  }
  if (s.size() < n) return 0;
  for (std::size_t i = 1; i < n; ++i) {
    if ((b(i) & 0xC0u) != 0x80u) return 0;
    cp = (cp << 6) | (b(i) & 0x3Fu);
  }
  const bool overlong = (n == 3 && cp < 0x800) || (n == 4 && cp < 0x10000);
  if (overlong || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  if (cp >= 0x80 && cp <= 0x9F) return 0;  // C1 controls (U+009B is CSI): escaped
  return n;
}

/// Appends `text` escaped to `out` (the rules of quote()), up to `max_bytes` bytes of it; returns
/// how many bytes of `text` it consumed.
std::size_t escape(std::string& out, std::string_view text, std::size_t max_bytes) {
  std::size_t i = 0;
  while (i < text.size() && i < max_bytes) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7F) {
      out += static_cast<char>(c);
      ++i;
      continue;
    }
    if (c >= 0x80) {
      if (const std::size_t n = utf8_length(text.substr(i)); n > 0) {
        out.append(text.substr(i, n));
        i += n;
        continue;
      }
    }
    switch (c) {
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default: out += fmt::format("\\x{:02x}", c); break;
    }
    ++i;
  }
  return i;
}
}  // namespace

std::string printable(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  escape(out, text, text.size());
  return out;
}

std::string quote(std::string_view text, std::size_t max_bytes) {
  std::string out = "'";
  if (escape(out, text, max_bytes) < text.size()) out += "...";
  out += '\'';
  return out;
}

}  // namespace cleanpath
