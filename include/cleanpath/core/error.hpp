#pragma once
// The one error type of cleanpath. Every stage throws cleanpath::Error for bad input, bad
// configuration or degenerate geometry; the CLI turns it into one line
//   cleanpath: error: FILE: what is wrong (at line N / byte N)
// and exit code 2. Internal invariant violations are not Errors (they are bugs).

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

namespace cleanpath {

/// Where in a file a problem was found. `kind == none` when the problem concerns the whole file.
struct Location {
  enum class Kind { none, line, byte, key } kind = Kind::none;
  std::uint64_t value = 0;  ///< 1-based line number, or 0-based byte offset
  std::string key;          ///< configuration key (Kind::key)

  static Location line(std::uint64_t n) { return {Kind::line, n, {}}; }
  static Location byte(std::uint64_t n) { return {Kind::byte, n, {}}; }
  static Location at_key(std::string k) { return {Kind::key, 0, std::move(k)}; }
};

class Error : public std::runtime_error {
 public:
  /// An error not tied to a file (e.g. a bad command-line value).
  explicit Error(const std::string& message);
  /// An error in `file` (printed as given), at `where`.
  Error(const std::filesystem::path& file, const std::string& message, Location where = {});

  const std::string& file() const { return file_; }
  const std::string& message() const { return message_; }
  const Location& location() const { return where_; }

 private:
  std::string file_;
  std::string message_;
  Location where_;
};

/// Throw an Error for `file` at `where`.
[[noreturn]] void fail(const std::filesystem::path& file, const std::string& message,
                       Location where = {});
/// Throw an Error not tied to a file.
[[noreturn]] void fail(const std::string& message);

/// `text` made safe for one terminal line, escaped as quote() escapes (`\n`, `\t`, `\x1b`, `\x00`;
/// valid UTF-8 kept), whole and without quotes. Idempotent. Every Error's what() and every log line
/// pass through it, so that a newline in a YAML key or a
/// file name cannot split the one error line, and bytes from a file cannot drive the terminal.
std::string printable(std::string_view text);

/// `text` (file content: a token, a header line) in single quotes, safe to print in a message:
/// control characters, DEL, C1 controls and bytes that are not UTF-8 are escaped (\n \r \t, otherwise
/// \xHH: NUL is \x00), so nothing from a file reaches the terminal as a control sequence and a NUL
/// cannot cut a message short. Valid UTF-8 is kept. More than `max_bytes` bytes of `text` are cut
/// (at a character boundary) and marked with "...". Every message that quotes file content uses it.
/// (Not named `quoted`: with a std::string argument, argument-dependent lookup picks std::quoted.)
std::string quote(std::string_view text, std::size_t max_bytes = 60);

}  // namespace cleanpath
