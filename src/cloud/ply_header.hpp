#pragma once
// The PLY header (private to io_ply.cpp): scalar types, elements, properties, and the parser that
// turns the text between "ply" and "end_header" into them.
//
// Accepted: format ascii / binary_little_endian / binary_big_endian, version 1.0; comment and
// obj_info lines; any elements in any order with any properties; scalar types char uchar short
// ushort int uint float double and their sized aliases int8 ... float64; list properties with an
// integer count type. Line endings "\n" or "\r\n". Limits: element counts up to 2^63-1 (the reader
// then checks them against the file size); a header line longer than the file is "missing
// end_header".

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cleanpath::ply {

enum class Scalar : std::uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };

/// Bytes of one binary value of type `t`.
constexpr std::size_t scalar_size(Scalar t) {
  switch (t) {
    case Scalar::i8:
    case Scalar::u8:
      return 1;
    case Scalar::i16:
    case Scalar::u16:
      return 2;
    case Scalar::i32:
    case Scalar::u32:
    case Scalar::f32:
      return 4;
    case Scalar::f64:
      return 8;
  }
  return 0;
}
constexpr bool is_integer(Scalar t) { return t != Scalar::f32 && t != Scalar::f64; }
/// True for the signed integer types (char, short, int).
constexpr bool is_signed_integer(Scalar t) { return t == Scalar::i8 || t == Scalar::i16 || t == Scalar::i32; }
/// The type named `name` ("uchar", "uint8", "float32", ...), or nothing.
std::optional<Scalar> parse_scalar(std::string_view name);
/// The PLY 1.0 name ("uchar", "float", ...).
const char* scalar_name(Scalar t);

struct Property {
  std::string name;
  Scalar type = Scalar::f32;  ///< value type (list items for a list)
  bool is_list = false;
  Scalar count_type = Scalar::u8;  ///< list count type (integer)
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
  std::uint64_t line = 0;  ///< header line of the "element" keyword

  bool has_lists() const;
  /// Bytes of one binary record when every property is a scalar; for elements with lists, the
  /// smallest possible record (every list empty).
  std::size_t min_binary_size() const;
  /// Index of the property named `name`, or -1.
  int find(std::string_view name) const;
};

enum class Encoding { ascii, binary_little_endian, binary_big_endian };
const char* encoding_name(Encoding e);

struct Header {
  Encoding encoding = Encoding::ascii;
  std::vector<Element> elements;
  std::size_t data_offset = 0;  ///< first byte after the end_header line
  std::uint64_t data_line = 0;  ///< 1-based line number of the first data line (ascii)
};

/// Parses the header at the start of `bytes`; throws Error naming `file` at the offending line.
Header parse_header(const std::filesystem::path& file, std::string_view bytes);

}  // namespace cleanpath::ply
