#include "cloud/ply_header.hpp"

#include <charconv>

#include "cleanpath/core/error.hpp"

namespace cleanpath::ply {

std::optional<Scalar> parse_scalar(std::string_view n) {
  if (n == "char" || n == "int8") return Scalar::i8;
  if (n == "uchar" || n == "uint8") return Scalar::u8;
  if (n == "short" || n == "int16") return Scalar::i16;
  if (n == "ushort" || n == "uint16") return Scalar::u16;
  if (n == "int" || n == "int32") return Scalar::i32;
  if (n == "uint" || n == "uint32") return Scalar::u32;
  if (n == "float" || n == "float32") return Scalar::f32;
  if (n == "double" || n == "float64") return Scalar::f64;
  return std::nullopt;
}

const char* scalar_name(Scalar t) {
  switch (t) {
    case Scalar::i8:
      return "char";
    case Scalar::u8:
      return "uchar";
    case Scalar::i16:
      return "short";
    case Scalar::u16:
      return "ushort";
    case Scalar::i32:
      return "int";
    case Scalar::u32:
      return "uint";
    case Scalar::f32:
      return "float";
    case Scalar::f64:
      return "double";
  }
  return "?";
}

const char* encoding_name(Encoding e) {
  switch (e) {
    case Encoding::ascii:
      return "ascii";
    case Encoding::binary_little_endian:
      return "binary_little_endian";
    case Encoding::binary_big_endian:
      return "binary_big_endian";
  }
  return "?";
}

bool Element::has_lists() const {
  for (const auto& p : properties)
    if (p.is_list) return true;
  return false;
}

std::size_t Element::min_binary_size() const {
  std::size_t n = 0;
  for (const auto& p : properties) n += scalar_size(p.is_list ? p.count_type : p.type);
  return n;
}

int Element::find(std::string_view n) const {
  for (std::size_t i = 0; i < properties.size(); ++i)
    if (properties[i].name == n) return static_cast<int>(i);
  return -1;
}

namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

/// Splits a header line into whitespace-separated words.
std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t b = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

/// Element and property names reach messages and `cleanpath info`: nothing quote() would escape
/// (control characters, bytes that are not UTF-8) in them.
void check_name(const std::filesystem::path& file, const char* what, std::string_view name, Location here) {
  const std::string q = quote(name, name.size());
  if (q.size() != name.size() + 2 || q.compare(1, name.size(), name) != 0)
    fail(file, std::string(what) + " name " + quote(name) + " contains a control character or is not UTF-8",
         here);
}

}  // namespace

Header parse_header(const std::filesystem::path& file, std::string_view bytes) {
  Header h;
  std::size_t pos = 0;
  std::uint64_t line_no = 0;
  // Returns the next line without its terminator, or nothing at end of file without a newline.
  auto next_line = [&](std::string_view& line) {
    if (pos >= bytes.size()) return false;
    const std::size_t nl = bytes.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? bytes.size() : nl;
    line = bytes.substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = nl == std::string_view::npos ? bytes.size() : nl + 1;
    ++line_no;
    return true;
  };

  std::string_view line;
  if (!next_line(line) || line != "ply")
    fail(file,
         bytes.empty() ? "empty file, not a PLY file"
                       : "not a PLY file (missing \"ply\" magic on the first line)",
         Location::line(1));

  bool have_format = false;
  bool have_end = false;
  while (next_line(line)) {
    const auto w = words(line);
    if (w.empty()) continue;
    const std::string_view key = w[0];
    const auto here = Location::line(line_no);
    if (key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      if (have_format) fail(file, "second format line in the PLY header", here);
      if (w.size() != 3)
        fail(file,
             "bad format line " + quote(line) + " (expected 'format ascii|binary_little_endian|binary_big_endian 1.0')",
             here);
      if (w[1] == "ascii")
        h.encoding = Encoding::ascii;
      else if (w[1] == "binary_little_endian")
        h.encoding = Encoding::binary_little_endian;
      else if (w[1] == "binary_big_endian")
        h.encoding = Encoding::binary_big_endian;
      else
        fail(file,
             "unknown PLY format " + quote(w[1]) + " (expected ascii, binary_little_endian or binary_big_endian)",
             here);
      if (w[2] != "1.0") fail(file, "unsupported PLY version " + quote(w[2]) + " (expected 1.0)", here);
      have_format = true;
      continue;
    }
    if (!have_format) fail(file, "the PLY header must give its format line right after \"ply\"", here);
    if (key == "element") {
      if (w.size() != 3)
        fail(file, "bad element line " + quote(line) + " (expected 'element NAME COUNT')", here);
      Element e;
      check_name(file, "element", w[1], here);
      e.name = std::string(w[1]);
      e.line = line_no;
      const auto cs = w[2];
      const auto r = std::from_chars(cs.data(), cs.data() + cs.size(), e.count);
      if (r.ec != std::errc{} || r.ptr != cs.data() + cs.size() || e.count > (std::uint64_t{1} << 63))
        fail(file,
             "bad count " + quote(cs) + " for element " + e.name + " (expected a non-negative integer)",
             here);
      for (const auto& other : h.elements)
        if (other.name == e.name) fail(file, "element " + e.name + " declared twice", here);
      h.elements.push_back(std::move(e));
      continue;
    }
    if (key == "property") {
      if (h.elements.empty()) fail(file, "property before any element in the PLY header", here);
      Element& e = h.elements.back();
      Property p;
      if (w.size() >= 2 && w[1] == "list") {
        if (w.size() != 5)
          fail(file,
               "bad list property line " + quote(line) + " (expected 'property list COUNT_TYPE ITEM_TYPE NAME')",
               here);
        const auto ct = parse_scalar(w[2]);
        if (!ct) fail(file, "unknown property type " + quote(w[2]), here);
        if (!is_integer(*ct))
          fail(file, "list count type must be an integer type, not " + quote(w[2]), here);
        const auto it = parse_scalar(w[3]);
        if (!it) fail(file, "unknown property type " + quote(w[3]), here);
        p.is_list = true;
        p.count_type = *ct;
        p.type = *it;
        p.name = std::string(w[4]);
      } else {
        if (w.size() != 3)
          fail(file, "bad property line " + quote(line) + " (expected 'property TYPE NAME')", here);
        const auto t = parse_scalar(w[1]);
        if (!t) fail(file, "unknown property type " + quote(w[1]), here);
        p.type = *t;
        p.name = std::string(w[2]);
      }
      check_name(file, "property", p.name, here);
      if (e.find(p.name) >= 0)
        fail(file, "property " + p.name + " declared twice in element " + e.name, here);
      e.properties.push_back(std::move(p));
      continue;
    }
    if (key == "end_header") {
      have_end = true;
      break;
    }
    fail(file, "unexpected line in the PLY header: " + quote(line), here);
  }
  if (!have_format) fail(file, "missing format line in the PLY header", Location::line(line_no + 1));
  if (!have_end) fail(file, "missing end_header: the PLY header never ends", Location::line(line_no + 1));
  h.data_offset = pos;
  h.data_line = line_no + 1;
  return h;
}

}  // namespace cleanpath::ply
