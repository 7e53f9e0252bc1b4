// PCD (Point Cloud Library format) reader and writer.
//
// Reads PCD v0.5, v0.6 and v0.7: header lines VERSION, FIELDS (or the old COLUMNS), SIZE, TYPE,
// COUNT (optional, default 1), WIDTH, HEIGHT, VIEWPOINT (optional, ignored), POINTS (optional:
// WIDTH*HEIGHT), DATA ascii | binary | binary_compressed, and # comment lines. Fields used by name:
// x y z (required), normal_x normal_y normal_z (all three or none), rgb (4 bytes, packed
// 0x00RRGGBB as float or integer) or rgba (4 bytes, 0xAARRGGBB, alpha ignored), intensity. Every
// other field (curvature, label, "_" padding, COUNT > 1 arrays, any I/U 1/2/4/8 or F 4/8) is
// skipped. Used fields must have COUNT 1.
//   binary             records of all fields (array of structures), little-endian;
//   binary_compressed  uint32 compressed size, uint32 uncompressed size, then LZF data that
//                      decodes to one block per field (all points' values of a field together,
//                      in field order; "_" padding fields are not stored, as PCL writes them);
//   ascii              one point per line, COUNT values per field. An rgb token that is a plain
//                      integer is the packed value itself (PCL writes it so), otherwise the float
//                      whose bits are the packed value.
// Points with a NaN/Inf coordinate are dropped and counted; organized clouds (HEIGHT > 1) are read
// as plain clouds and their width/height reported. All counts are checked against the file size
// before anything is allocated. Binary decoding is parallel over fixed chunks of points.
//
// Writes v0.7: x y z [normal_x normal_y normal_z] [rgb] [intensity], all F 4, rgb packed as the
// float whose bits are 0x00RRGGBB (alpha 0, so never a NaN pattern), WIDTH = points, HEIGHT 1. ASCII
// floats are the shortest text that reads back to the same float; in ascii, rgb is declared TYPE U
// and written as the packed integer, as PCL 1.13 does (PCL reads an F rgb token as a float value).
#include <sys/mman.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "cleanpath/cloud/io.hpp"
#include "core/memory.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/parallel.hpp"
#include "cloud/lzf.hpp"
#include "cloud/point_limit.hpp"

static_assert(std::endian::native == std::endian::little, "PCD binary data is read as little-endian");
static_assert(sizeof(Eigen::Vector3f) == 12, "positions are written as packed float triples");

namespace cleanpath {
namespace fs = std::filesystem;

namespace {

enum class Kind : std::uint8_t { i8, u8, i16, u16, i32, u32, i64, u64, f32, f64 };
enum class DataKind { ascii, binary, binary_compressed };

struct Field {
  std::string name;
  char type = 'F';
  std::uint32_t size = 4;
  std::uint64_t count = 1;
  Kind kind = Kind::f32;
  std::uint64_t offset = 0;      ///< byte offset within an array-of-structures record
  std::uint64_t soa_offset = 0;  ///< sum of bytes() of the earlier fields stored in compressed blocks
  std::uint64_t token = 0;       ///< index of the field's first value on an ascii line
  std::uint64_t bytes() const { return std::uint64_t{size} * count; }
  bool padding() const { return name == "_"; }
};

struct Header {
  std::vector<Field> fields;
  std::uint64_t width = 0, height = 0, points = 0;
  DataKind data = DataKind::ascii;
  std::size_t data_start = 0;   ///< byte offset of the first data byte
  std::uint64_t data_line = 0;  ///< line number of the DATA line
  std::uint64_t record = 0;     ///< bytes per binary record
  std::uint64_t soa_record = 0; ///< bytes per point in compressed blocks (no "_" fields)
  std::uint64_t tokens = 0;     ///< values per ascii line
  std::uint64_t fields_line = 0, type_line = 0;
};

/// Indices (into Header::fields) of the fields we use; -1 when absent.
struct Plan {
  int x = -1, y = -1, z = -1;
  int nx = -1, ny = -1, nz = -1;
  int color = -1;
  int intensity = -1;
  bool normals() const { return nx >= 0; }
};

// ---- memory ------------------------------------------------------------------------------------
// advise_huge_pages / resize_fresh: core/memory.hpp.

/// Map the page tables of a region of a mapped file in one call instead of one fault per page.
void prefault(const void* p, std::size_t bytes) {
#ifdef MADV_POPULATE_READ
  const std::uintptr_t a = reinterpret_cast<std::uintptr_t>(p) & ~std::uintptr_t{4095};
  ::madvise(reinterpret_cast<void*>(a), bytes + (reinterpret_cast<std::uintptr_t>(p) - a), MADV_POPULATE_READ);
#else
  (void)p;
  (void)bytes;
#endif
}

std::string_view trim(std::string_view s) {
  const auto ws = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; };
  while (!s.empty() && ws(s.front())) s.remove_prefix(1);
  while (!s.empty() && ws(s.back())) s.remove_suffix(1);
  return s;
}

/// Splits on blanks into `out` (cleared first).
void split(std::string_view s, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  const std::size_t n = s.size();
  while (i < n) {
    while (i < n && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
    if (i >= n) break;
    std::size_t j = i;
    while (j < n && s[j] != ' ' && s[j] != '\t' && s[j] != '\r') ++j;
    out.push_back(s.substr(i, j - i));
    i = j;
  }
}

bool parse_u64(std::string_view s, std::uint64_t& v) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_double(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_float(std::string_view s, float& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::string shown(std::string_view s) { return quote(s, 40); }  // file content in a message

Kind kind_of(char type, std::uint32_t size) {
  switch (type) {
    case 'I': return size == 1 ? Kind::i8 : size == 2 ? Kind::i16 : size == 4 ? Kind::i32 : Kind::i64;
    case 'U': return size == 1 ? Kind::u8 : size == 2 ? Kind::u16 : size == 4 ? Kind::u32 : Kind::u64;
    default: return size == 4 ? Kind::f32 : Kind::f64;
  }
}

Header parse_header(const fs::path& path, std::string_view text) {
  if (text.empty()) fail(path, "empty file (no PCD header)");
  Header h;
  std::vector<std::string_view> tok;
  std::vector<std::string_view> names, sizes, types, counts;
  std::uint64_t line_version = 0, line_fields = 0, line_size = 0, line_type = 0, line_count = 0,
                line_width = 0, line_height = 0, line_viewpoint = 0, line_points = 0;
  std::size_t pos = 0;
  std::uint64_t line = 0;
  bool have_data = false;
  while (!have_data) {
    if (pos >= text.size()) fail(path, "header ends without a DATA line", Location::line(line + 1));
    const std::size_t eol = text.find('\n', pos);
    const std::size_t end = eol == std::string_view::npos ? text.size() : eol;
    const std::string_view raw = trim(text.substr(pos, end - pos));
    const std::size_t next = eol == std::string_view::npos ? text.size() : eol + 1;
    ++line;
    pos = next;
    if (raw.empty() || raw.front() == '#') continue;
    split(raw, tok);
    const std::string_view key = tok.front();
    const std::size_t nvalues = tok.size() - 1;
    auto once = [&](std::uint64_t& seen) {
      if (seen != 0)
        fail(path, fmt::format("duplicate {} line (first at line {})", key, seen), Location::line(line));
      seen = line;
    };
    auto one_value = [&]() {
      if (nvalues != 1)
        fail(path, fmt::format("{} needs exactly one value, found {}", key, nvalues), Location::line(line));
      return tok[1];
    };
    auto dimension = [&](std::uint64_t& v) {
      const std::string_view s = one_value();
      if (!parse_u64(s, v) || v > std::numeric_limits<std::uint32_t>::max())
        fail(path, fmt::format("{} {} is not a whole number below 2^32", key, shown(s)), Location::line(line));
    };
    if (key == "VERSION") {
      once(line_version);
      const std::string_view v = one_value();
      if (v != ".5" && v != "0.5" && v != ".6" && v != "0.6" && v != ".7" && v != "0.7")
        fail(path, fmt::format("unsupported VERSION {} (expected 0.5, 0.6 or 0.7)", shown(v)),
             Location::line(line));
    } else if (key == "FIELDS" || key == "COLUMNS") {
      once(line_fields);
      if (nvalues == 0) fail(path, "FIELDS line lists no fields", Location::line(line));
      names.assign(tok.begin() + 1, tok.end());
      // Names reach messages and `cleanpath info`; a repeated name would make two fields one
      // (the first would win silently). "_" is PCL's padding and repeats legitimately.
      for (std::size_t i = 0; i < names.size(); ++i) {
        const std::string q = quote(names[i], names[i].size());
        if (q.size() != names[i].size() + 2 || q.compare(1, names[i].size(), names[i]) != 0)
          fail(path, fmt::format("field name {} contains a control character or is not UTF-8", shown(names[i])),
               Location::line(line));
        if (names[i] == "_") continue;
        for (std::size_t j = 0; j < i; ++j)
          if (names[j] == names[i])
            fail(path, fmt::format("field {} appears twice in FIELDS (fields {} and {})", shown(names[i]), j + 1,
                                   i + 1),
                 Location::line(line));
      }
    } else if (key == "SIZE") {
      once(line_size);
      sizes.assign(tok.begin() + 1, tok.end());
    } else if (key == "TYPE") {
      once(line_type);
      types.assign(tok.begin() + 1, tok.end());
    } else if (key == "COUNT") {
      once(line_count);
      counts.assign(tok.begin() + 1, tok.end());
    } else if (key == "WIDTH") {
      once(line_width);
      dimension(h.width);
    } else if (key == "HEIGHT") {
      once(line_height);
      dimension(h.height);
    } else if (key == "VIEWPOINT") {
      once(line_viewpoint);
      double d = 0;
      if (nvalues != 7) fail(path, fmt::format("VIEWPOINT needs 7 numbers, found {}", nvalues), Location::line(line));
      for (std::size_t i = 1; i < tok.size(); ++i)
        if (!parse_double(tok[i], d))
          fail(path, fmt::format("VIEWPOINT value {} is not a number", shown(tok[i])), Location::line(line));
    } else if (key == "POINTS") {
      once(line_points);
      const std::string_view s = one_value();
      if (!parse_u64(s, h.points))
        fail(path, fmt::format("POINTS {} is not a whole number", shown(s)), Location::line(line));
    } else if (key == "DATA") {
      const std::string_view s = one_value();
      if (s == "ascii") h.data = DataKind::ascii;
      else if (s == "binary") h.data = DataKind::binary;
      else if (s == "binary_compressed") h.data = DataKind::binary_compressed;
      else
        fail(path, fmt::format("unknown DATA kind {} (expected ascii, binary or binary_compressed)", shown(s)),
             Location::line(line));
      h.data_line = line;
      h.data_start = next;
      have_data = true;
    } else {
      fail(path, fmt::format("not a PCD header line: {}", shown(raw)), Location::line(line));
    }
  }

  // Field table.
  const Location at_data = Location::line(h.data_line);
  if (line_fields == 0) fail(path, "header has no FIELDS line", at_data);
  if (line_size == 0) fail(path, "header has no SIZE line", at_data);
  if (line_type == 0) fail(path, "header has no TYPE line", at_data);
  auto same_length = [&](const std::vector<std::string_view>& v, std::string_view what, std::uint64_t at) {
    if (v.size() != names.size())
      fail(path, fmt::format("{} has {} values but FIELDS has {}", what, v.size(), names.size()), Location::line(at));
  };
  same_length(sizes, "SIZE", line_size);
  same_length(types, "TYPE", line_type);
  if (line_count != 0) same_length(counts, "COUNT", line_count);
  h.fields.resize(names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    Field& f = h.fields[i];
    f.name = std::string(names[i]);
    std::uint64_t size = 0;
    if (!parse_u64(sizes[i], size) || (size != 1 && size != 2 && size != 4 && size != 8))
      fail(path, fmt::format("SIZE {} of field {} is not 1, 2, 4 or 8", shown(sizes[i]), shown(f.name)),
           Location::line(line_size));
    f.size = static_cast<std::uint32_t>(size);
    if (types[i] != "I" && types[i] != "U" && types[i] != "F")
      fail(path, fmt::format("TYPE {} of field {} is not I, U or F", shown(types[i]), shown(f.name)),
           Location::line(line_type));
    f.type = types[i][0];
    if (f.type == 'F' && f.size != 4 && f.size != 8)
      fail(path, fmt::format("field {} is TYPE F with SIZE {} (floats must be 4 or 8 bytes)", shown(f.name), f.size),
           Location::line(line_type));
    f.kind = kind_of(f.type, f.size);
    if (line_count != 0) {
      if (!parse_u64(counts[i], f.count) || f.count == 0 || f.count > (std::uint64_t{1} << 31))
        fail(path, fmt::format("COUNT {} of field {} is not a whole number from 1 to 2^31", shown(counts[i]), shown(f.name)),
             Location::line(line_count));
    }
    f.offset = h.record;
    f.token = h.tokens;
    h.record += f.bytes();
    h.tokens += f.count;
    if (!f.padding()) {
      f.soa_offset = h.soa_record;
      h.soa_record += f.bytes();
    }
  }
  h.fields_line = line_fields;
  h.type_line = line_type;

  // Dimensions (old files may give only POINTS, or only WIDTH).
  if (line_width == 0 && line_height == 0) {
    if (line_points == 0) fail(path, "header has neither WIDTH/HEIGHT nor POINTS", at_data);
    if (h.points > std::numeric_limits<std::uint32_t>::max())
      fail(path, fmt::format("POINTS {} does not fit a PCD width (below 2^32)", h.points), Location::line(line_points));
    h.width = h.points;
    h.height = 1;
  } else {
    if (line_width == 0) fail(path, "header has HEIGHT but no WIDTH", Location::line(line_height));
    if (line_height == 0) h.height = 1;
    const std::uint64_t wh = h.width * h.height;  // both < 2^32: no overflow
    if (line_points == 0) {
      h.points = wh;
    } else if (h.points != wh) {
      fail(path, fmt::format("POINTS {} is not WIDTH x HEIGHT = {} x {} = {}", h.points, h.width, h.height, wh),
           Location::line(line_points));
    }
  }
  return h;
}

Plan make_plan(const fs::path& path, const Header& h) {
  Plan p;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    const std::string& n = h.fields[i].name;
    int* slot = nullptr;
    if (n == "x") slot = &p.x;
    else if (n == "y") slot = &p.y;
    else if (n == "z") slot = &p.z;
    else if (n == "normal_x") slot = &p.nx;
    else if (n == "normal_y") slot = &p.ny;
    else if (n == "normal_z") slot = &p.nz;
    else if (n == "rgb" || n == "rgba") slot = &p.color;
    else if (n == "intensity") slot = &p.intensity;
    if (slot == nullptr || *slot >= 0) continue;  // unused, or rgb and rgba both (the first wins)
    *slot = static_cast<int>(i);
  }
  if (p.x < 0 || p.y < 0 || p.z < 0)
    fail(path, "FIELDS has no x, y and z (needed for positions)", Location::line(h.fields_line));
  if (p.nx < 0 || p.ny < 0 || p.nz < 0) p.nx = p.ny = p.nz = -1;
  for (int i : {p.x, p.y, p.z, p.nx, p.ny, p.nz, p.color, p.intensity}) {
    if (i < 0) continue;
    const Field& f = h.fields[static_cast<std::size_t>(i)];
    if (f.count != 1)
      fail(path, fmt::format("field {} has COUNT {}; cleanpath reads it only with COUNT 1", shown(f.name), f.count),
           Location::line(h.fields_line));
  }
  if (p.color >= 0 && h.fields[static_cast<std::size_t>(p.color)].size != 4) {
    const Field& f = h.fields[static_cast<std::size_t>(p.color)];
    fail(path, fmt::format("field {} has SIZE {}; a packed colour is 4 bytes", shown(f.name), f.size),
         Location::line(h.type_line));
  }
  return p;
}

// ---- binary decoding ---------------------------------------------------------------------------

/// One field's values: point i is at base + i * stride.
struct Column {
  const std::uint8_t* base = nullptr;
  std::size_t stride = 0;
  Kind kind = Kind::f32;
};

/// double -> float without undefined behaviour: magnitudes beyond the float range become infinite.
inline float narrow(double v) {
  constexpr double kMax = std::numeric_limits<float>::max();
  if (v > kMax) return std::numeric_limits<float>::infinity();
  if (v < -kMax) return -std::numeric_limits<float>::infinity();
  return static_cast<float>(v);
}

template <typename T>
inline T load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

inline float load_float(const Column& c, std::size_t i) {
  const std::uint8_t* p = c.base + i * c.stride;
  switch (c.kind) {
    case Kind::f32: return load<float>(p);
    case Kind::f64: return narrow(load<double>(p));
    case Kind::i8: return static_cast<float>(load<std::int8_t>(p));
    case Kind::u8: return static_cast<float>(load<std::uint8_t>(p));
    case Kind::i16: return static_cast<float>(load<std::int16_t>(p));
    case Kind::u16: return static_cast<float>(load<std::uint16_t>(p));
    case Kind::i32: return static_cast<float>(load<std::int32_t>(p));
    case Kind::u32: return static_cast<float>(load<std::uint32_t>(p));
    case Kind::i64: return static_cast<float>(load<std::int64_t>(p));
    case Kind::u64: return static_cast<float>(load<std::uint64_t>(p));
  }
  return 0.0f;
}

inline Rgb unpack_rgb(std::uint32_t v) {
  return {static_cast<std::uint8_t>((v >> 16) & 0xff), static_cast<std::uint8_t>((v >> 8) & 0xff),
          static_cast<std::uint8_t>(v & 0xff)};
}

inline bool finite3(float x, float y, float z) {
  return std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
}

constexpr std::size_t kGrain = std::size_t{1} << 16;  // points per chunk (fixed: deterministic)

/// Decodes `points` records given as columns; drops non-finite positions. Two passes over fixed
/// chunks: count the finite points of each chunk, then decode each chunk to its place.
PointCloud decode_columns(const Column& cx, const Column& cy, const Column& cz, const Column* normals,
                          const Column* color, const Column* intensity, std::size_t points,
                          std::uint64_t& dropped) {
  const bool fast = cx.kind == Kind::f32 && cy.kind == Kind::f32 && cz.kind == Kind::f32;
  auto position = [&](std::size_t i, float& x, float& y, float& z) {
    if (fast) {
      x = load<float>(cx.base + i * cx.stride);
      y = load<float>(cy.base + i * cy.stride);
      z = load<float>(cz.base + i * cz.stride);
    } else {
      x = load_float(cx, i);
      y = load_float(cy, i);
      z = load_float(cz, i);
    }
  };
  const std::size_t chunks = chunk_count(points, kGrain);
  std::vector<std::size_t> kept(chunks + 1, 0);
  tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t c) {
    const std::size_t b = c * kGrain, e = std::min(points, b + kGrain);
    std::size_t k = 0;
    float x, y, z;
    for (std::size_t i = b; i < e; ++i) {
      position(i, x, y, z);
      k += finite3(x, y, z) ? 1 : 0;
    }
    kept[c + 1] = k;
  });
  for (std::size_t c = 0; c < chunks; ++c) kept[c + 1] += kept[c];
  const std::size_t total = kept[chunks];
  dropped = points - total;

  PointCloud cloud;
  resize_fresh(cloud.positions, total);
  if (normals) resize_fresh(cloud.normals, total);
  if (color) resize_fresh(cloud.colors, total);
  if (intensity) resize_fresh(cloud.intensity, total);
  tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t c) {
    const std::size_t b = c * kGrain, e = std::min(points, b + kGrain);
    std::size_t o = kept[c];
    float x, y, z;
    for (std::size_t i = b; i < e; ++i) {
      position(i, x, y, z);
      if (!finite3(x, y, z)) continue;
      cloud.positions[o] = Eigen::Vector3f(x, y, z);
      if (normals)
        cloud.normals[o] = Eigen::Vector3f(load_float(normals[0], i), load_float(normals[1], i), load_float(normals[2], i));
      if (color) cloud.colors[o] = unpack_rgb(load<std::uint32_t>(color->base + i * color->stride));
      if (intensity) cloud.intensity[o] = load_float(*intensity, i);
      ++o;
    }
  });
  return cloud;
}

PointCloud decode_layout(const Header& h, const Plan& p, const std::uint8_t* data, bool soa, bool pad_in_soa,
                         std::uint64_t& dropped) {
  auto col = [&](int idx) {
    const Field& f = h.fields[static_cast<std::size_t>(idx)];
    Column c;
    c.kind = f.kind;
    if (soa) {
      const std::uint64_t off = pad_in_soa ? f.offset : f.soa_offset;
      c.base = data + off * h.points;
      c.stride = f.bytes();
    } else {
      c.base = data + f.offset;
      c.stride = h.record;
    }
    return c;
  };
  Column normals[3];
  if (p.normals()) normals[0] = col(p.nx), normals[1] = col(p.ny), normals[2] = col(p.nz);
  Column color, intensity;
  if (p.color >= 0) color = col(p.color);
  if (p.intensity >= 0) intensity = col(p.intensity);
  return decode_columns(col(p.x), col(p.y), col(p.z), p.normals() ? normals : nullptr,
                        p.color >= 0 ? &color : nullptr, p.intensity >= 0 ? &intensity : nullptr,
                        h.points, dropped);
}

PointCloud read_binary(const fs::path& path, const MappedFile& file, const Header& h, const Plan& p,
                       std::uint64_t& dropped, std::uint64_t max_points) {
  const std::uint64_t avail = file.size() - h.data_start;
  if (h.points > avail / h.record) {
    const std::uint64_t whole = avail / h.record;
    std::uint64_t need = 0;
    const std::string need_text = __builtin_mul_overflow(h.points, h.record, &need)
                                      ? std::string("more than 2^64")
                                      : fmt::format("{}", need);
    fail(path, fmt::format("binary data truncated: POINTS {} of {} bytes need {} bytes but the file has {} "
                           "after the header ({} whole points)",
                           h.points, h.record, need_text, avail, whole),
         Location::byte(h.data_start + whole * h.record));
  }
  check_point_limit(path, h.points, max_points, "the header declares", "points");
  const std::uint8_t* data = reinterpret_cast<const std::uint8_t*>(file.view().data()) + h.data_start;
  prefault(data, h.points * h.record);
  return decode_layout(h, p, data, false, false, dropped);
}

PointCloud read_compressed(const fs::path& path, const MappedFile& file, const Header& h, const Plan& p,
                           std::uint64_t& dropped, std::uint64_t max_points) {
  const std::uint8_t* bytes = reinterpret_cast<const std::uint8_t*>(file.view().data());
  const std::uint64_t avail = file.size() - h.data_start;
  if (avail < 8)
    fail(path, fmt::format("binary_compressed data truncated: {} bytes after the header, need 8 for the two sizes", avail),
         Location::byte(h.data_start));
  const std::uint32_t compressed = load<std::uint32_t>(bytes + h.data_start);
  const std::uint32_t uncompressed = load<std::uint32_t>(bytes + h.data_start + 4);
  if (compressed > avail - 8)
    fail(path, fmt::format("compressed size {} exceeds the {} bytes left in the file", compressed, avail - 8),
         Location::byte(h.data_start));
  // Blocks hold the non-padding fields (as PCL writes them); accept padding too if the size says so.
  bool pad_in_soa = false;
  const bool fits = h.points <= std::numeric_limits<std::uint32_t>::max() / std::max<std::uint64_t>(h.soa_record, 1);
  if (!fits || h.points * h.soa_record != uncompressed) {
    const bool fits_full = h.points <= std::numeric_limits<std::uint32_t>::max() / h.record;
    if (h.record != h.soa_record && fits_full && h.points * h.record == uncompressed) {
      pad_in_soa = true;
    } else {
      fail(path, fmt::format("uncompressed size {} is not POINTS x bytes per point = {} x {}", uncompressed,
                             h.points, h.soa_record),
           Location::byte(h.data_start + 4));
    }
  }
  if (uncompressed > std::uint64_t{compressed} * lzf::max_expansion)
    fail(path, fmt::format("uncompressed size {} is impossible from {} compressed bytes (LZF expands at most {}x)",
                           uncompressed, compressed, lzf::max_expansion),
         Location::byte(h.data_start + 4));
  check_point_limit(path, h.points, max_points, "the header declares", "points");
  const std::unique_ptr<std::uint8_t[]> buf(new std::uint8_t[uncompressed]);  // not zeroed: LZF fills it
  advise_huge_pages(buf.get(), uncompressed);
  const lzf::DecodeResult r = lzf::decompress({bytes + h.data_start + 8, compressed}, {buf.get(), uncompressed});
  if (!r.ok)
    fail(path, fmt::format("corrupt LZF data: {}", r.what), Location::byte(h.data_start + 8 + r.error_at));
  if (r.written != uncompressed)
    fail(path, fmt::format("LZF data decodes to {} bytes but the header says {}", r.written, uncompressed),
         Location::byte(h.data_start + 8 + compressed));
  return decode_layout(h, p, buf.get(), true, pad_in_soa, dropped);
}

// ---- ascii decoding ----------------------------------------------------------------------------

float ascii_value(const fs::path& path, const Field& f, std::string_view t, std::uint64_t line) {
  if (f.type == 'F') {
    if (f.size == 4) {
      float v;
      if (parse_float(t, v)) return v;
    } else {
      double v;
      if (parse_double(t, v)) return narrow(v);
    }
  } else {
    std::int64_t i;
    std::string_view s = t;
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    const auto r = std::from_chars(s.data(), s.data() + s.size(), i);
    if (r.ec == std::errc() && r.ptr == s.data() + s.size()) return static_cast<float>(i);
    std::uint64_t u;
    if (parse_u64(s, u)) return static_cast<float>(u);
    double d;
    if (parse_double(t, d)) return narrow(d);
  }
  fail(path, fmt::format("{} is not a number (field {})", shown(t), f.name), Location::line(line));
}

std::uint32_t ascii_color(const fs::path& path, const Field& f, std::string_view t, std::uint64_t line) {
  std::uint64_t u;
  if (parse_u64(t, u) && u <= std::numeric_limits<std::uint32_t>::max()) return static_cast<std::uint32_t>(u);
  if (f.type == 'F') {
    float v;
    if (parse_float(t, v)) return std::bit_cast<std::uint32_t>(v);
  } else if (f.type == 'I') {
    std::int64_t i;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), i);
    if (r.ec == std::errc() && r.ptr == t.data() + t.size() && i >= std::numeric_limits<std::int32_t>::min() && i < 0)
      return static_cast<std::uint32_t>(static_cast<std::int32_t>(i));
  }
  fail(path, fmt::format("{} is not a packed colour (field {})", shown(t), f.name), Location::line(line));
}

PointCloud read_ascii(const fs::path& path, const MappedFile& file, const Header& h, const Plan& p,
                      std::uint64_t& dropped, std::uint64_t max_points) {
  const std::string_view text = file.view().substr(h.data_start);
  // Each point needs its values, one separator each (blank or newline): 2 bytes per value, less
  // the final newline.
  if (h.points > 0 && (h.points > (text.size() + 1) / 2 / h.tokens))
    fail(path, fmt::format("POINTS {} with {} values each cannot fit in the {} bytes of ascii data", h.points,
                           h.tokens, text.size()),
         Location::line(h.data_line + 1));
  check_point_limit(path, h.points, max_points, "the header declares", "points");
  PointCloud cloud;
  cloud.positions.reserve(h.points);
  if (p.normals()) cloud.normals.reserve(h.points);
  if (p.color >= 0) cloud.colors.reserve(h.points);
  if (p.intensity >= 0) cloud.intensity.reserve(h.points);
  const Field& fx = h.fields[static_cast<std::size_t>(p.x)];
  const Field& fy = h.fields[static_cast<std::size_t>(p.y)];
  const Field& fz = h.fields[static_cast<std::size_t>(p.z)];

  std::vector<std::string_view> tok;
  std::uint64_t line = h.data_line;
  std::uint64_t read = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t eol = text.find('\n', pos);
    const std::size_t end = eol == std::string_view::npos ? text.size() : eol;
    const std::string_view raw = text.substr(pos, end - pos);
    pos = eol == std::string_view::npos ? text.size() : eol + 1;
    ++line;
    split(raw, tok);
    if (tok.empty()) continue;
    if (read == h.points)
      fail(path, fmt::format("more data lines than POINTS {}", h.points), Location::line(line));
    if (tok.size() != h.tokens)
      fail(path, fmt::format("line has {} values; expected {} (one per field value)", tok.size(), h.tokens),
           Location::line(line));
    ++read;
    const float x = ascii_value(path, fx, tok[fx.token], line);
    const float y = ascii_value(path, fy, tok[fy.token], line);
    const float z = ascii_value(path, fz, tok[fz.token], line);
    if (!finite3(x, y, z)) {
      ++dropped;
      continue;
    }
    cloud.positions.emplace_back(x, y, z);
    if (p.normals()) {
      const Field& a = h.fields[static_cast<std::size_t>(p.nx)];
      const Field& b = h.fields[static_cast<std::size_t>(p.ny)];
      const Field& c = h.fields[static_cast<std::size_t>(p.nz)];
      cloud.normals.emplace_back(ascii_value(path, a, tok[a.token], line), ascii_value(path, b, tok[b.token], line),
                                 ascii_value(path, c, tok[c.token], line));
    }
    if (p.color >= 0) {
      const Field& f = h.fields[static_cast<std::size_t>(p.color)];
      cloud.colors.push_back(unpack_rgb(ascii_color(path, f, tok[f.token], line)));
    }
    if (p.intensity >= 0) {
      const Field& f = h.fields[static_cast<std::size_t>(p.intensity)];
      cloud.intensity.push_back(ascii_value(path, f, tok[f.token], line));
    }
  }
  if (read < h.points)
    fail(path, fmt::format("ascii data ends after {} of POINTS {} points", read, h.points), Location::line(line + 1));
  return cloud;
}

// ---- writing -----------------------------------------------------------------------------------

struct OutField {
  const char* name;
  // value of point i as the 4 bytes written
  int source;  // 0..2 position, 3..5 normal, 6 rgb, 7 intensity
};

inline std::uint32_t field_bits(const PointCloud& c, int source, std::size_t i) {
  switch (source) {
    case 0: case 1: case 2: return std::bit_cast<std::uint32_t>(c.positions[i][source]);
    case 3: case 4: case 5: return std::bit_cast<std::uint32_t>(c.normals[i][source - 3]);
    case 6: {
      const Rgb& k = c.colors[i];
      return (std::uint32_t{k.r} << 16) | (std::uint32_t{k.g} << 8) | std::uint32_t{k.b};
    }
    default: return std::bit_cast<std::uint32_t>(c.intensity[i]);
  }
}

std::vector<OutField> out_fields(const PointCloud& c) {
  std::vector<OutField> f{{"x", 0}, {"y", 1}, {"z", 2}};
  if (c.has_normals()) f.insert(f.end(), {{"normal_x", 3}, {"normal_y", 4}, {"normal_z", 5}});
  if (c.has_colors()) f.push_back({"rgb", 6});
  if (c.has_intensity()) f.push_back({"intensity", 7});
  return f;
}

std::string make_header(const std::vector<OutField>& fields, std::size_t points, const char* data,
                        bool ascii) {
  std::string names, sizes, types, counts;
  for (const OutField& f : fields) {
    names += std::string(" ") + f.name;
    sizes += " 4";
    types += (ascii && f.source == 6) ? " U" : " F";  // ascii rgb is the packed integer (as PCL)
    counts += " 1";
  }
  return fmt::format(
      "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS{}\nSIZE{}\nTYPE{}\nCOUNT{}\nWIDTH {}\n"
      "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {}\nDATA {}\n",
      names, sizes, types, counts, points, points, data);
}

void append_float(std::string& s, float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, r.ptr);
}

void write_ascii_body(AtomicFile& out, const PointCloud& c, const std::vector<OutField>& fields) {
  const std::size_t n = c.size();
  constexpr std::size_t kBlockChunks = 32;  // chunks formatted per write (bounds memory)
  const std::size_t chunks = chunk_count(n, kGrain);
  std::vector<std::string> text(std::min(chunks, kBlockChunks));
  for (std::size_t first = 0; first < chunks; first += kBlockChunks) {
    const std::size_t last = std::min(chunks, first + kBlockChunks);
    tbb::parallel_for(first, last, [&](std::size_t ch) {
      std::string& s = text[ch - first];
      s.clear();
      const std::size_t b = ch * kGrain, e = std::min(n, b + kGrain);
      for (std::size_t i = b; i < e; ++i) {
        for (std::size_t k = 0; k < fields.size(); ++k) {
          if (k) s += ' ';
          if (fields[k].source == 6)
            fmt::format_to(std::back_inserter(s), "{}", field_bits(c, 6, i));
          else
            append_float(s, std::bit_cast<float>(field_bits(c, fields[k].source, i)));
        }
        s += '\n';
      }
    });
    for (std::size_t ch = first; ch < last; ++ch) out.write(text[ch - first]);
  }
}

void write_binary_body(AtomicFile& out, const PointCloud& c, const std::vector<OutField>& fields) {
  const std::size_t n = c.size();
  if (fields.size() == 3) {  // x y z only: the positions are the records
    out.write(c.positions.data(), n * sizeof(Eigen::Vector3f));
    return;
  }
  const std::size_t record = 4 * fields.size();
  constexpr std::size_t kBlockChunks = 16;
  const std::size_t chunks = chunk_count(n, kGrain);
  std::vector<std::uint32_t> buf(std::min(n, kBlockChunks * kGrain) * fields.size());
  for (std::size_t first = 0; first < chunks; first += kBlockChunks) {
    const std::size_t last = std::min(chunks, first + kBlockChunks);
    tbb::parallel_for(first, last, [&](std::size_t ch) {
      const std::size_t b = ch * kGrain, e = std::min(n, b + kGrain);
      std::uint32_t* o = buf.data() + (b - first * kGrain) * fields.size();
      for (std::size_t i = b; i < e; ++i)
        for (const OutField& f : fields) *o++ = field_bits(c, f.source, i);
    });
    const std::size_t b = first * kGrain, e = std::min(n, last * kGrain);
    out.write(buf.data(), (e - b) * record);
  }
}

void write_compressed_body(const fs::path& path, AtomicFile& out, const PointCloud& c,
                           const std::vector<OutField>& fields) {
  const std::size_t n = c.size();
  const std::uint64_t total = std::uint64_t{n} * 4 * fields.size();
  if (total > std::numeric_limits<std::uint32_t>::max())
    fail(path, fmt::format("{} points are too many for PCD binary_compressed (its sizes are 32-bit); use binary", n));
  std::vector<std::uint32_t> soa;
  resize_fresh(soa, n * fields.size());
  const std::size_t chunks = chunk_count(n, kGrain);
  tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t ch) {
    const std::size_t b = ch * kGrain, e = std::min(n, b + kGrain);
    for (std::size_t k = 0; k < fields.size(); ++k) {
      std::uint32_t* block = soa.data() + k * n;
      for (std::size_t i = b; i < e; ++i) block[i] = field_bits(c, fields[k].source, i);
    }
  });
  const std::span<const std::uint8_t> raw(reinterpret_cast<const std::uint8_t*>(soa.data()), soa.size() * 4);
  const std::size_t room = lzf::chunks_bound(raw.size());
  const std::unique_ptr<std::uint8_t[]> scratch(new std::uint8_t[room]);
  advise_huge_pages(scratch.get(), room);
  const std::vector<std::span<const std::uint8_t>> packed = lzf::compress_chunks(raw, {scratch.get(), room});
  std::uint64_t packed_size = 0;
  for (const auto& part : packed) packed_size += part.size();
  if (packed_size > std::numeric_limits<std::uint32_t>::max())
    fail(path, "compressed data exceeds 4 GiB, too large for PCD binary_compressed; use binary");
  const std::uint32_t sizes[2] = {static_cast<std::uint32_t>(packed_size), static_cast<std::uint32_t>(total)};
  out.write(sizes, sizeof sizes);
  for (const auto& part : packed) out.write(part.data(), part.size());
}

}  // namespace

PointCloud read_pcd(const fs::path& path, ReadReport* report, std::uint64_t max_points) {
  const MappedFile file(path, stream_byte_limit(max_points));
  const Header h = parse_header(path, file.view());
  const Plan plan = make_plan(path, h);
  std::uint64_t dropped = 0;
  PointCloud cloud;
  const char* kind = "";
  switch (h.data) {
    case DataKind::ascii: cloud = read_ascii(path, file, h, plan, dropped, max_points); kind = "pcd ascii"; break;
    case DataKind::binary: cloud = read_binary(path, file, h, plan, dropped, max_points); kind = "pcd binary"; break;
    case DataKind::binary_compressed:
      cloud = read_compressed(path, file, h, plan, dropped, max_points);
      kind = "pcd binary_compressed";
      break;
  }
  if (report) {
    report->format = kind;
    report->fields.clear();
    for (const Field& f : h.fields) report->fields.push_back(f.name);
    report->points_in_file = h.points;
    report->non_finite_dropped = dropped;
    report->width = static_cast<std::uint32_t>(h.width);
    report->height = static_cast<std::uint32_t>(h.height);
  }
  return cloud;
}

void write_pcd(const fs::path& path, const PointCloud& cloud, Encoding encoding) {
  const char* data = nullptr;
  switch (encoding) {
    case Encoding::ascii: data = "ascii"; break;
    case Encoding::binary: data = "binary"; break;
    case Encoding::binary_compressed: data = "binary_compressed"; break;
    case Encoding::binary_big_endian:
      fail(path, "PCD has no big-endian encoding (use ascii, binary or binary_compressed)");
  }
  if (!cloud.consistent()) fail(path, "cannot write: the cloud's attributes do not match its point count");
  if (cloud.size() > std::numeric_limits<std::uint32_t>::max())
    fail(path, fmt::format("{} points exceed the PCD WIDTH limit (2^32 - 1)", cloud.size()));
  const std::vector<OutField> fields = out_fields(cloud);
  AtomicFile out(path);
  out.write(make_header(fields, cloud.size(), data, encoding == Encoding::ascii));
  switch (encoding) {
    case Encoding::ascii: write_ascii_body(out, cloud, fields); break;
    case Encoding::binary: write_binary_body(out, cloud, fields); break;
    default: write_compressed_body(path, out, cloud, fields); break;
  }
  out.commit();
}

}  // namespace cleanpath
