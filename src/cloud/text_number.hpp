#pragma once
// Private helpers of the text-based readers and writers (XYZ/CSV/PTS, ASCII STL, OBJ): number
// parsing with std::from_chars and shortest round-trip formatting with std::to_chars. Locale-free
// (a '.' decimal point always), allocation-free.

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>

namespace cleanpath::textnum {

/// Parses the whole of `tok` as a float. Accepts a leading '+', "nan", "inf"/"infinity"; values
/// beyond float range become ±inf, values below it 0 (as strtof would). False when `tok` is not
/// entirely a number.
inline bool parse_float(std::string_view tok, float& out) {
  const char* first = tok.data();
  const char* last = tok.data() + tok.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  auto [ptr, ec] = std::from_chars(first, last, out);
  if (ptr != last) return false;
  if (ec == std::errc()) return true;
  if (ec != std::errc::result_out_of_range) return false;
  // Out of float range: let strtod decide between overflow (±inf) and underflow (0).
  char buf[128];
  const std::size_t n = static_cast<std::size_t>(last - first);
  if (n >= sizeof buf) return false;
  std::memcpy(buf, first, n);
  buf[n] = '\0';
  const double d = std::strtod(buf, nullptr);
  constexpr double kMax = std::numeric_limits<float>::max();
  out = d > kMax ? std::numeric_limits<float>::infinity()
        : d < -kMax ? -std::numeric_limits<float>::infinity()
                    : static_cast<float>(d);
  return true;
}

/// Parses the whole of `tok` as a non-negative integer that fits in uint64.
inline bool parse_count(std::string_view tok, std::uint64_t& out) {
  if (tok.empty()) return false;
  auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && ptr == tok.data() + tok.size();
}

/// Parses the whole of `tok` as a signed 64-bit integer (leading '+' allowed).
inline bool parse_int(std::string_view tok, long long& out) {
  const char* first = tok.data();
  const char* last = tok.data() + tok.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  auto [ptr, ec] = std::from_chars(first, last, out);
  return ec == std::errc() && ptr == last;
}

/// True when `tok` reads as a number (so a line of only non-numbers is a header).
inline bool is_number(std::string_view tok) {
  float f;
  return parse_float(tok, f);
}

/// Appends the shortest decimal text that reads back as exactly `v`.
inline void append_float(std::string& s, float v) {
  char buf[32];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  (void)ec;  // 32 bytes always suffice for a float
  s.append(buf, ptr);
}

inline void append_uint(std::string& s, unsigned long long v) {
  char buf[24];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  (void)ec;
  s.append(buf, ptr);
}

}  // namespace cleanpath::textnum
