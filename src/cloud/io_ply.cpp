// PLY reader and writer (ascii, binary_little_endian, binary_big_endian; version 1.0).
//
// Reading. The header (cloud/ply_header.hpp) is checked against the file size before anything is
// allocated: every element needs at least count x (smallest record) bytes, so a 1 KB file claiming
// 10^12 vertices fails at once. Vertex properties used: x y z (required), nx ny nz (or
// normal_x ...), red green blue (or r g b, diffuse_red ...), intensity (or scalar_intensity,
// reflectance, any case); all others are read past. Colours: uchar kept, ushort divided by 257,
// float/double taken as 0..1 and scaled to 0..255, other integer types clamped to 0..255.
// Faces: the "face" element's vertex_indices (or vertex_index) list; polygons are fan-triangulated,
// lists of fewer than 3 indices are skipped, an index outside the vertex element is an error.
// Any other element (edge, material, range_grid, ...) is walked past, lists included. In ascii,
// every record is one line: a line with more or fewer values than the header (and, for lists,
// the list counts) make is an error (blank lines between records are skipped). Points with
// a NaN/Inf coordinate are dropped (and faces touching them). Binary vertex records of fixed size
// are decoded in parallel over fixed chunks (memcpy fast path for x y z float32 native order).
// Trailing bytes after the last element are ignored.
//
// Writing: x y z float, nx ny nz float, red green blue uchar, intensity float (those the cloud has),
// then "face" with "list uchar int vertex_indices" (uint when indices exceed 2^31-1) for a mesh.
// ASCII floats are printed in the shortest form that reads back bit-exact (std::to_chars). Binary
// bodies are built in parallel in fixed chunks and written in order through AtomicFile.

#include <fmt/format.h>
#include <sys/mman.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "cleanpath/cloud/io.hpp"
#include "core/memory.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/parallel.hpp"
#include "cloud/ply_header.hpp"
#include "cloud/point_limit.hpp"

namespace cleanpath {
namespace fs = std::filesystem;
using ply::Scalar;

namespace {

static_assert(sizeof(Eigen::Vector3f) == 12, "positions must be packed float triples");
constexpr bool kNativeLittle = std::endian::native == std::endian::little;
constexpr std::size_t kChunk = 1 << 16;  // records per parallel chunk (fixed: deterministic)

// ---- binary values ---------------------------------------------------------------------------

template <class T>
T load(const char* p, bool swap) {
  if constexpr (sizeof(T) == 1) {
    T v;
    std::memcpy(&v, p, 1);
    return v;
  } else {
    using U = std::conditional_t<sizeof(T) == 2, std::uint16_t,
                                 std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
    U u;
    std::memcpy(&u, p, sizeof u);
    if (swap) {
      if constexpr (sizeof(T) == 2)
        u = __builtin_bswap16(u);
      else if constexpr (sizeof(T) == 4)
        u = __builtin_bswap32(u);
      else
        u = __builtin_bswap64(u);
    }
    return std::bit_cast<T>(u);
  }
}

template <class T>
void store(char* p, T v, bool swap) {
  if constexpr (sizeof(T) == 1) {
    std::memcpy(p, &v, 1);
  } else {
    using U = std::conditional_t<sizeof(T) == 2, std::uint16_t,
                                 std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
    U u = std::bit_cast<U>(v);
    if (swap) {
      if constexpr (sizeof(T) == 2)
        u = __builtin_bswap16(u);
      else if constexpr (sizeof(T) == 4)
        u = __builtin_bswap32(u);
      else
        u = __builtin_bswap64(u);
    }
    std::memcpy(p, &u, sizeof u);
  }
}

double load_value(const char* p, Scalar t, bool swap) {
  switch (t) {
    case Scalar::i8:
      return load<std::int8_t>(p, swap);
    case Scalar::u8:
      return load<std::uint8_t>(p, swap);
    case Scalar::i16:
      return load<std::int16_t>(p, swap);
    case Scalar::u16:
      return load<std::uint16_t>(p, swap);
    case Scalar::i32:
      return load<std::int32_t>(p, swap);
    case Scalar::u32:
      return load<std::uint32_t>(p, swap);
    case Scalar::f32:
      return load<float>(p, swap);
    case Scalar::f64:
      return load<double>(p, swap);
  }
  return 0.0;
}

/// An integer-typed value (list counts, indices); t must be an integer type.
std::int64_t load_integer(const char* p, Scalar t, bool swap) {
  switch (t) {
    case Scalar::i8:
      return load<std::int8_t>(p, swap);
    case Scalar::u8:
      return load<std::uint8_t>(p, swap);
    case Scalar::i16:
      return load<std::int16_t>(p, swap);
    case Scalar::u16:
      return load<std::uint16_t>(p, swap);
    case Scalar::i32:
      return load<std::int32_t>(p, swap);
    case Scalar::u32:
      return load<std::uint32_t>(p, swap);
    default:
      return 0;
  }
}

/// Calls f.template operator()<T, Swap>() with T the C++ type of `t` and Swap = `swap`, so loops
/// over many values decode with the type and byte order fixed at compile time.
template <class F>
void with_type(Scalar t, bool swap, F&& f) {
  const auto go = [&]<class T>() {
    if (swap)
      f.template operator()<T, true>();
    else
      f.template operator()<T, false>();
  };
  switch (t) {
    case Scalar::i8:
      go.template operator()<std::int8_t>();
      break;
    case Scalar::u8:
      go.template operator()<std::uint8_t>();
      break;
    case Scalar::i16:
      go.template operator()<std::int16_t>();
      break;
    case Scalar::u16:
      go.template operator()<std::uint16_t>();
      break;
    case Scalar::i32:
      go.template operator()<std::int32_t>();
      break;
    case Scalar::u32:
      go.template operator()<std::uint32_t>();
      break;
    case Scalar::f32:
      go.template operator()<float>();
      break;
    case Scalar::f64:
      go.template operator()<double>();
      break;
  }
}

bool finite_bits(const Eigen::Vector3f& v) {
  // Exponent all ones = NaN or Inf. Bit test (not std::isfinite) so it vectorises.
  const auto e = [](float f) { return (std::bit_cast<std::uint32_t>(f) & 0x7f800000u) != 0x7f800000u; };
  const bool x = e(v.x()), y = e(v.y()), z = e(v.z());
  return x & y & z;
}

bool is_ws(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

// ---- vertex layout ---------------------------------------------------------------------------

std::string lower(std::string_view s) {
  std::string o(s);
  for (auto& c : o) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

/// Which vertex properties feed which attribute (indices into Element::properties, -1 = absent).
struct VertexLayout {
  int xyz[3] = {-1, -1, -1};
  int normal[3] = {-1, -1, -1};
  int color[3] = {-1, -1, -1};
  int intensity = -1;
  bool normals() const { return normal[0] >= 0; }
  bool colors() const { return color[0] >= 0; }
};

/// The first name set of which all three are scalar properties of `e`, written into out[3].
void find_triple(const ply::Element& e, std::initializer_list<std::array<const char*, 3>> sets, int out[3]) {
  for (const auto& s : sets) {
    int idx[3];
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      idx[k] = e.find(s[static_cast<std::size_t>(k)]);
      if (idx[k] < 0 || e.properties[static_cast<std::size_t>(idx[k])].is_list) ok = false;
    }
    if (ok) {
      for (int k = 0; k < 3; ++k) out[k] = idx[k];
      return;
    }
  }
}

VertexLayout vertex_layout(const fs::path& file, const ply::Element& e) {
  VertexLayout L;
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const int i = e.find(names[k]);
    if (i < 0)
      fail(file, fmt::format("the vertex element has no {} property (x, y and z are required)", names[k]),
           Location::line(e.line));
    if (e.properties[static_cast<std::size_t>(i)].is_list)
      fail(file, fmt::format("vertex property {} is a list, expected a scalar", names[k]),
           Location::line(e.line));
    L.xyz[k] = i;
  }
  find_triple(e, {{"nx", "ny", "nz"}, {"normal_x", "normal_y", "normal_z"}}, L.normal);
  find_triple(e,
              {{"red", "green", "blue"}, {"r", "g", "b"}, {"diffuse_red", "diffuse_green", "diffuse_blue"}},
              L.color);
  for (std::size_t i = 0; i < e.properties.size(); ++i) {
    const std::string n = lower(e.properties[i].name);
    if (!e.properties[i].is_list && (n == "intensity" || n == "scalar_intensity" || n == "reflectance")) {
      L.intensity = static_cast<int>(i);
      break;
    }
  }
  return L;
}

/// A colour component of C++ type T: uchar as is, ushort / 257, float and double taken as 0..1
/// (clamped) and scaled to 0..255, other integers clamped to 0..255.
template <class T>
std::uint8_t to_color_of(T v) {
  if constexpr (std::is_same_v<T, std::uint8_t>) {
    return v;
  } else if constexpr (std::is_same_v<T, std::uint16_t>) {
    return static_cast<std::uint8_t>((static_cast<unsigned>(v) + 128u) / 257u);
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!(v > T(0))) return 0;
    return static_cast<std::uint8_t>(std::lround(std::min(static_cast<double>(v), 1.0) * 255.0));
  } else {
    return static_cast<std::uint8_t>(std::clamp<std::int64_t>(v, 0, 255));
  }
}

/// A colour component read from text (any value, clamped into the type's range first).
std::uint8_t to_color(double v, Scalar t) {
  if (!(v > 0.0)) return 0;  // also NaN
  switch (t) {
    case Scalar::u16:
      return to_color_of(static_cast<std::uint16_t>(std::min(std::round(v), 65535.0)));
    case Scalar::f32:
    case Scalar::f64:
      return to_color_of(v);
    default:
      return static_cast<std::uint8_t>(std::min(std::round(v), 255.0));
  }
}

/// Allocates the attributes the layout provides for `n` points (n checked against the file size).
void allocate(PointCloud& c, const VertexLayout& L, std::size_t n) {
  resize_fresh(c.positions, n);
  if (L.normals()) resize_fresh(c.normals, n);
  if (L.colors()) resize_fresh(c.colors, n);
  if (L.intensity >= 0) resize_fresh(c.intensity, n);
}

// ---- the reader ------------------------------------------------------------------------------

struct Reader {
  const fs::path& file;
  std::string_view bytes;
  ply::Header h;
  bool swap = false;
  const ply::Element* vertex = nullptr;
  VertexLayout layout;
  std::uint64_t faces_in_file = 0;
  std::size_t nonfinite = 0;
  PointCloud cloud;

  [[noreturn]] void fail_at_byte(std::size_t at, const std::string& what) const {
    fail(file, what, Location::byte(at));
  }

  Reader(const fs::path& f, std::string_view b) : file(f), bytes(b) {}
  std::uint64_t max_points = kDefaultMaxPoints;

  /// Upper bound check of every element against the bytes after the header, before allocating:
  /// binary records need at least min_binary_size() bytes, ascii values at least one character
  /// and one separator (the very last may lack it).
  void check_sizes() const {
    const bool ascii = h.encoding == ply::Encoding::ascii;
    const std::uint64_t avail = bytes.size() - h.data_offset + (ascii ? 1 : 0);
    std::uint64_t need = 0;
    for (const auto& e : h.elements) {
      const std::uint64_t rec = ascii ? 2 * e.properties.size() : e.min_binary_size();
      if (rec == 0 || e.count == 0) continue;
      if (e.count > (avail - need) / rec) {
        const std::string what = fmt::format(
            "truncated or corrupt: the header declares {} {} records of at least {} bytes{}, but only {} "
            "bytes "
            "follow the header{}",
            e.count, e.name, rec, ascii ? " of text" : "", bytes.size() - h.data_offset,
            need ? fmt::format(" (at least {} of them taken by earlier elements)", need) : "");
        if (ascii) fail(file, what, Location::line(e.line));
        fail_at_byte(h.data_offset, what);
      }
      need += e.count * rec;
    }
  }

  /// Fixed-size records of `e` at `pos` must fit in the file (earlier lists may have used more
  /// than their minimum).
  void check_fits(const ply::Element& e, std::size_t pos) const {
    const std::size_t rec = e.min_binary_size();
    if (rec && e.count > remaining(pos) / rec)
      fail_at_byte(pos, fmt::format("truncated: {} {} records of {} bytes need {} bytes, only {} are left",
                                    e.count, e.name, rec, e.count * rec, remaining(pos)));
  }

  void read_header() {
    h = ply::parse_header(file, bytes);
    swap = (h.encoding == ply::Encoding::binary_little_endian) != kNativeLittle;
    for (const auto& e : h.elements)
      if (e.name == "vertex") vertex = &e;
    if (!vertex) fail(file, "no vertex element in the PLY header", Location::line(h.data_line - 1));
    layout = vertex_layout(file, *vertex);
    for (const auto& e : h.elements) {
      if (e.name != "face") continue;
      const int fi = face_list(e);
      if (fi < 0) continue;
      const auto& p = e.properties[static_cast<std::size_t>(fi)];
      if (!ply::is_integer(p.type))
        fail(file,
             fmt::format("face property {} must have an integer item type, not {}", p.name,
                         ply::scalar_name(p.type)),
             Location::line(e.line));
      if (vertex->count > std::numeric_limits<std::uint32_t>::max())
        fail(file, fmt::format("{} vertices: too many for a mesh (at most 2^32-1)", vertex->count),
             Location::line(vertex->line));
    }
    check_sizes();  // first: a count the file cannot hold is corruption, not a large scan
    check_point_limit(file, vertex->count, max_points, "the header declares", "vertices",
                      Location::line(vertex->line));
  }

  static int face_list(const ply::Element& e) {
    for (const char* n : {"vertex_indices", "vertex_index"}) {
      const int i = e.find(n);
      if (i >= 0 && e.properties[static_cast<std::size_t>(i)].is_list) return i;
    }
    return -1;
  }

  void add_polygon(const std::int64_t* idx, std::size_t n) {
    for (std::size_t k = 1; k + 1 < n; ++k)
      cloud.faces.push_back({static_cast<std::uint32_t>(idx[0]), static_cast<std::uint32_t>(idx[k]),
                             static_cast<std::uint32_t>(idx[k + 1])});
  }

  [[noreturn]] void bad_index(std::uint64_t face, std::int64_t v, Location where) const {
    fail(file,
         fmt::format("face {} has vertex index {} out of range (the file has {} vertices)", face, v,
                     vertex->count),
         std::move(where));
  }

  // ---- binary ----

  void read_binary() {
    std::size_t pos = h.data_offset;
    for (const auto& e : h.elements) {
      if (&e == vertex)
        pos = binary_vertices(e, pos);
      else if (e.name == "face" && face_list(e) >= 0)
        pos = binary_faces(e, pos);
      else
        pos = binary_skip(e, pos);
    }
  }

  std::size_t remaining(std::size_t pos) const { return bytes.size() - pos; }

  /// Steps over property `p` of record `r` of `e` at `pos` (a list: its count and items), with
  /// bounds checks; returns the position after it.
  std::size_t skip_property(const ply::Element& e, std::uint64_t r, const ply::Property& p,
                            std::size_t pos) const {
    const std::size_t head = ply::scalar_size(p.is_list ? p.count_type : p.type);
    if (remaining(pos) < head)
      fail_at_byte(pos,
                   fmt::format("truncated: the file ends inside {} {} (property {})", e.name, r, p.name));
    if (!p.is_list) return pos + head;
    const std::int64_t n = list_length(e, r, p, pos);
    return pos + head + static_cast<std::size_t>(n) * ply::scalar_size(p.type);
  }

  /// The count of list `p` at `pos` (its count bytes are in the file), checked: not negative and
  /// its items fit in the file.
  std::int64_t list_length(const ply::Element& e, std::uint64_t r, const ply::Property& p,
                           std::size_t pos) const {
    const std::size_t head = ply::scalar_size(p.count_type);
    const std::int64_t n = load_integer(bytes.data() + pos, p.count_type, swap);
    if (n < 0)
      fail_at_byte(pos, fmt::format("negative list count {} in {} {} (property {})", n, e.name, r, p.name));
    if (static_cast<std::uint64_t>(n) > (remaining(pos) - head) / ply::scalar_size(p.type))
      fail_at_byte(
          pos,
          fmt::format(
              "truncated or corrupt: list count {} in {} {} (property {}) overruns the file ({} bytes left)",
              n, e.name, r, p.name, remaining(pos) - head));
    return n;
  }

  /// Walks one record of `e` starting at `pos`; fills `offsets` (start of each property) when
  /// given and returns the position after the record.
  std::size_t walk_record(const ply::Element& e, std::uint64_t r, std::size_t pos,
                          std::vector<std::size_t>* offsets) const {
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      if (offsets) (*offsets)[i] = pos;
      pos = skip_property(e, r, e.properties[i], pos);
    }
    return pos;
  }

  std::size_t binary_skip(const ply::Element& e, std::size_t pos) {
    if (!e.has_lists()) {
      check_fits(e, pos);
      return pos + e.count * e.min_binary_size();
    }
    for (std::uint64_t r = 0; r < e.count; ++r) pos = walk_record(e, r, pos, nullptr);
    return pos;
  }

  void decode_vertex(const char* rec, const std::size_t* off, std::size_t i) {
    const auto& P = vertex->properties;
    auto val = [&](int prop) {
      const auto k = static_cast<std::size_t>(prop);
      return load_value(rec + off[k], P[k].type, swap);
    };
    auto& pt = cloud.positions[i];
    for (int k = 0; k < 3; ++k) pt[k] = static_cast<float>(val(layout.xyz[k]));
    if (layout.normals())
      for (int k = 0; k < 3; ++k) cloud.normals[i][k] = static_cast<float>(val(layout.normal[k]));
    if (layout.colors()) {
      std::uint8_t c[3];
      for (int k = 0; k < 3; ++k)
        c[k] = to_color(val(layout.color[k]), P[static_cast<std::size_t>(layout.color[k])].type);
      cloud.colors[i] = {c[0], c[1], c[2]};
    }
    if (layout.intensity >= 0) cloud.intensity[i] = static_cast<float>(val(layout.intensity));
  }

  /// Decodes records [b, e) of fixed size `rec` one used property at a time (a tight loop per
  /// column with its type and byte order fixed at compile time; a chunk stays in cache).
  void decode_columns(const char* base, std::size_t rec, const std::vector<std::size_t>& off, std::size_t b,
                      std::size_t e) {
    const auto& P = vertex->properties;
    const auto column = [&](int prop, auto&& put) {
      const auto k = static_cast<std::size_t>(prop);
      const char* at = base + off[k];
      with_type(P[k].type, swap, [&]<class T, bool Swap>() {
        for (std::size_t i = b; i < e; ++i) put(i, load<T>(at + i * rec, Swap));
      });
    };
    for (int k = 0; k < 3; ++k)
      column(layout.xyz[k], [&](std::size_t i, auto v) { cloud.positions[i][k] = static_cast<float>(v); });
    if (layout.normals())
      for (int k = 0; k < 3; ++k)
        column(layout.normal[k], [&](std::size_t i, auto v) { cloud.normals[i][k] = static_cast<float>(v); });
    if (layout.colors()) {
      std::uint8_t Rgb::*const member[3] = {&Rgb::r, &Rgb::g, &Rgb::b};
      for (int k = 0; k < 3; ++k) {
        const auto m = member[k];
        column(layout.color[k], [&](std::size_t i, auto v) { cloud.colors[i].*m = to_color_of(v); });
      }
    }
    if (layout.intensity >= 0)
      column(layout.intensity, [&](std::size_t i, auto v) { cloud.intensity[i] = static_cast<float>(v); });
  }

  std::size_t binary_vertices(const ply::Element& e, std::size_t pos) {
    const std::size_t n = e.count;
    allocate(cloud, layout, n);
    if (e.has_lists()) {  // rare: records of varying size, decoded in order
      std::vector<std::size_t> off(e.properties.size());
      for (std::size_t i = 0; i < n; ++i) {
        const std::size_t start = pos;
        pos = walk_record(e, i, pos, &off);
        for (auto& o : off) o -= start;
        decode_vertex(bytes.data() + start, off.data(), i);
        nonfinite += !finite_bits(cloud.positions[i]);
      }
      return pos;
    }
    check_fits(e, pos);
    const std::size_t rec = e.min_binary_size();
    std::vector<std::size_t> off(e.properties.size());
    for (std::size_t i = 0, o = 0; i < off.size(); o += ply::scalar_size(e.properties[i].type), ++i)
      off[i] = o;
    const auto& P = e.properties;
    const auto xi = [&](int k) { return static_cast<std::size_t>(layout.xyz[k]); };
    const bool xyz_f32 =
        !swap && P[xi(0)].type == Scalar::f32 && P[xi(1)].type == Scalar::f32 && P[xi(2)].type == Scalar::f32;
    const bool xyz_only = !layout.normals() && !layout.colors() && layout.intensity < 0;
    const bool packed =
        xyz_f32 && xyz_only && rec == 12 && off[xi(0)] == 0 && off[xi(1)] == 4 && off[xi(2)] == 8;
    // x y z nx ny nz float32 native order, nothing else: the layout cleanpath and most scanners write.
    const auto ni = [&](int k) { return static_cast<std::size_t>(layout.normal[k]); };
    const bool packed_normals =
        xyz_f32 && layout.normals() && !layout.colors() && layout.intensity < 0 && rec == 24 &&
        off[xi(0)] == 0 && off[xi(1)] == 4 && off[xi(2)] == 8 && P[ni(0)].type == Scalar::f32 &&
        P[ni(1)].type == Scalar::f32 && P[ni(2)].type == Scalar::f32 && off[ni(0)] == 12 &&
        off[ni(1)] == 16 && off[ni(2)] == 20;
    const char* base = bytes.data() + pos;
    const std::size_t chunks = chunk_count(n, kChunk);
    std::vector<std::size_t> bad(chunks, 0);
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, chunks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
          for (std::size_t c = r.begin(); c < r.end(); ++c) {
            const std::size_t b = c * kChunk, end = std::min(n, b + kChunk);
            if (packed) {
              std::memcpy(static_cast<void*>(cloud.positions.data() + b), base + b * 12, (end - b) * 12);
            } else if (packed_normals) {
              for (std::size_t i = b; i < end; ++i) {
                const char* p = base + i * 24;
                std::memcpy(static_cast<void*>(cloud.positions[i].data()), p, 12);
                std::memcpy(static_cast<void*>(cloud.normals[i].data()), p + 12, 12);
              }
            } else if (xyz_f32 && xyz_only) {
              for (std::size_t i = b; i < end; ++i) {
                const char* p = base + i * rec;
                auto& v = cloud.positions[i];
                std::memcpy(&v[0], p + off[xi(0)], 4);
                std::memcpy(&v[1], p + off[xi(1)], 4);
                std::memcpy(&v[2], p + off[xi(2)], 4);
              }
            } else {
              decode_columns(base, rec, off, b, end);
            }
            std::size_t k = 0;
            for (std::size_t i = b; i < end; ++i) k += !finite_bits(cloud.positions[i]);
            bad[c] = k;
          }
        });
    for (auto k : bad) nonfinite += k;
    return pos + n * rec;
  }

  std::size_t binary_faces(const ply::Element& e, std::size_t pos) {
    const std::size_t fi = static_cast<std::size_t>(face_list(e));
    const auto& fp = e.properties[fi];
    const std::size_t isz = ply::scalar_size(fp.type);
    faces_in_file = e.count;
    // A triangle takes at least count + 3 indices; cap the reservation by what the file can hold.
    cloud.faces.reserve(std::min<std::size_t>(e.count, remaining(pos) / (e.min_binary_size() + 3 * isz)));
    const std::int64_t nv = static_cast<std::int64_t>(vertex->count);
    std::vector<std::int64_t> idx;
    for (std::uint64_t r = 0; r < e.count; ++r) {
      for (std::size_t i = 0; i < e.properties.size(); ++i) {
        const auto& p = e.properties[i];
        if (i != fi) {
          pos = skip_property(e, r, p, pos);
          continue;
        }
        const std::size_t head = ply::scalar_size(p.count_type);
        if (remaining(pos) < head)
          fail_at_byte(pos, fmt::format("truncated: the file ends inside face {} (property {})", r, p.name));
        const std::int64_t n = list_length(e, r, p, pos);
        pos += head;
        idx.resize(static_cast<std::size_t>(n));
        for (std::int64_t k = 0; k < n; ++k, pos += isz) {
          const std::int64_t v = load_integer(bytes.data() + pos, p.type, swap);
          if (v < 0 || v >= nv) bad_index(r, v, Location::byte(pos));
          idx[static_cast<std::size_t>(k)] = v;
        }
        add_polygon(idx.data(), idx.size());
      }
    }
    return pos;
  }

  // ---- ascii ----

  const char* cur = nullptr;
  const char* end = nullptr;
  std::uint64_t line = 0;

  // A record is one line (PLY 1.0 ascii): it starts on a new line (blank lines between records
  // are skipped) and its values must end that line. The values are counted while tokenizing, so
  // a line with a value too many or too few is an error naming both counts instead of shifting
  // every later record by one value.
  std::uint64_t values = 0;         ///< values read of the current record
  std::uint64_t expected = 0;       ///< values it needs as far as known (lists add their items)
  std::uint64_t lists_pending = 0;  ///< its list counts not read yet (expected is then a minimum)

  static bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

  /// Moves to the first value of the next record of `e`, past blank lines.
  void begin_record(const ply::Element& e) {
    const std::uint64_t before = line;
    while (cur < end && is_ws(*cur)) {
      if (*cur == '\n') ++line;
      ++cur;
    }
    if (cur == end) line = before;  // at end of file: report the last line with data
    values = 0;
    expected = e.properties.size();
    lists_pending = 0;
    for (const auto& p : e.properties) lists_pending += p.is_list;
  }

  /// After the last value of record `r`: nothing but blanks may follow on its line.
  void end_record(const ply::Element& e, std::uint64_t r) {
    while (cur < end && is_blank(*cur)) ++cur;
    if (cur == end || *cur == '\n') return;
    std::uint64_t more = 0;
    for (const char* q = cur; q < end && *q != '\n';) {
      while (q < end && is_blank(*q)) ++q;
      if (q == end || *q == '\n') break;
      ++more;
      while (q < end && !is_ws(*q)) ++q;
    }
    wrong_count(e, r, values + more);
  }

  [[noreturn]] void wrong_count(const ply::Element& e, std::uint64_t r, std::uint64_t found) const {
    if (!e.has_lists())
      fail(file,
           fmt::format("line {} has {} values, the header declares {} per {} ({} {})", line, found, expected,
                       e.name, e.name, r),
           Location::line(line));
    fail(file,
         fmt::format("line {} has {} values, {} {} needs {}{} (its list counts included)", line, found, e.name, r,
                     lists_pending ? "at least " : "", expected),
         Location::line(line));
  }

  /// The next value of the current record, on its line.
  std::string_view need_token(const ply::Element& e, std::uint64_t r, const ply::Property& p) {
    while (cur < end && is_blank(*cur)) ++cur;
    const char* b = cur;
    while (cur < end && !is_ws(*cur)) ++cur;
    if (cur == b) {
      // The line ends early. Only blanks to the end of the file: the file was cut short.
      const char* q = cur;
      while (q < end && is_ws(*q)) ++q;
      if (q < end) wrong_count(e, r, values);
      fail(file,
           fmt::format("truncated: the file ends inside {} {} (property {}; the header declares {})", e.name,
                       r, p.name, e.count),
           Location::line(line));
    }
    ++values;
    return {b, static_cast<std::size_t>(cur - b)};
  }

  [[noreturn]] void bad_number(std::string_view t, const ply::Element& e, std::uint64_t r,
                               const ply::Property& p, const char* expected) const {
    fail(file,
         fmt::format("bad number {} in {} {} (property {}, expected {})", quote(t, 40), e.name, r, p.name,
                     expected),
         Location::line(line));
  }

  double number(std::string_view t, Scalar type, const ply::Element& e, std::uint64_t r,
                const ply::Property& p) {
    const char* b = t.data();
    const char* z = t.data() + t.size();
    if (b < z && *b == '+' && z - b > 1 && *(b + 1) != '-') ++b;
    if (type == Scalar::f32) {
      float f;
      const auto res = std::from_chars(b, z, f);
      if (res.ptr == z && res.ec == std::errc{}) return f;
      if (res.ptr != z || res.ec != std::errc::result_out_of_range) bad_number(t, e, r, p, "a number");
      return static_cast<float>(std::strtod(std::string(b, z).c_str(), nullptr));  // underflow / overflow
    }
    double d;
    const auto res = std::from_chars(b, z, d);
    if (res.ptr == z && res.ec == std::errc{}) return d;
    if (res.ptr != z || res.ec != std::errc::result_out_of_range) bad_number(t, e, r, p, "a number");
    return std::strtod(std::string(b, z).c_str(), nullptr);
  }

  std::int64_t integer(std::string_view t, const ply::Element& e, std::uint64_t r, const ply::Property& p) {
    std::int64_t v;
    const char* b = t.data();
    const char* z = t.data() + t.size();
    if (b < z && *b == '+') ++b;
    const auto res = std::from_chars(b, z, v);
    if (res.ptr != z || res.ec != std::errc{}) bad_number(t, e, r, p, "an integer");
    return v;
  }

  std::int64_t list_count(const ply::Element& e, std::uint64_t r, const ply::Property& p) {
    const std::int64_t n = integer(need_token(e, r, p), e, r, p);
    --lists_pending;
    if (n < 0)
      fail(file, fmt::format("negative list count {} in {} {} (property {})", n, e.name, r, p.name),
           Location::line(line));
    if (static_cast<std::uint64_t>(n) > static_cast<std::uint64_t>(end - cur) / 2 + 1)
      fail(file,
           fmt::format(
               "truncated or corrupt: list count {} in {} {} (property {}) overruns the file ({} bytes left)",
               n, e.name, r, p.name, end - cur),
           Location::line(line));
    expected += static_cast<std::uint64_t>(n);
    return n;
  }

  void read_ascii() {
    cur = bytes.data() + h.data_offset;
    end = bytes.data() + bytes.size();
    line = h.data_line;
    std::vector<double> vals;
    std::vector<std::int64_t> idx;
    const std::int64_t nv = static_cast<std::int64_t>(vertex->count);
    for (const auto& e : h.elements) {
      const bool is_vertex = &e == vertex;
      const int fi = e.name == "face" ? face_list(e) : -1;
      if (is_vertex) allocate(cloud, layout, e.count);
      if (fi >= 0) {
        faces_in_file = e.count;
        cloud.faces.reserve(std::min<std::size_t>(e.count, static_cast<std::size_t>(end - cur) / 8));
      }
      vals.assign(e.properties.size(), 0.0);
      if (e.properties.empty()) continue;  // records of no values take no line
      for (std::uint64_t r = 0; r < e.count; ++r) {
        begin_record(e);
        for (std::size_t i = 0; i < e.properties.size(); ++i) {
          const auto& p = e.properties[i];
          if (!p.is_list) {
            vals[i] = number(need_token(e, r, p), p.type, e, r, p);
            continue;
          }
          const std::int64_t n = list_count(e, r, p);
          const bool indices = static_cast<int>(i) == fi;
          if (indices) idx.resize(static_cast<std::size_t>(n));
          for (std::int64_t k = 0; k < n; ++k) {
            const auto t = need_token(e, r, p);
            if (indices) {
              const std::int64_t v = integer(t, e, r, p);
              if (v < 0 || v >= nv) bad_index(r, v, Location::line(line));
              idx[static_cast<std::size_t>(k)] = v;
            } else {
              number(t, p.type, e, r, p);
            }
          }
          if (indices) add_polygon(idx.data(), idx.size());
        }
        end_record(e, r);
        if (is_vertex) store_vertex(vals, r);
      }
    }
  }

  void store_vertex(const std::vector<double>& v, std::size_t i) {
    auto at = [&](int k) { return v[static_cast<std::size_t>(k)]; };
    for (int k = 0; k < 3; ++k) cloud.positions[i][k] = static_cast<float>(at(layout.xyz[k]));
    if (layout.normals())
      for (int k = 0; k < 3; ++k) cloud.normals[i][k] = static_cast<float>(at(layout.normal[k]));
    if (layout.colors()) {
      std::uint8_t c[3];
      for (int k = 0; k < 3; ++k)
        c[k] =
            to_color(at(layout.color[k]), vertex->properties[static_cast<std::size_t>(layout.color[k])].type);
      cloud.colors[i] = {c[0], c[1], c[2]};
    }
    if (layout.intensity >= 0) cloud.intensity[i] = static_cast<float>(at(layout.intensity));
    nonfinite += !finite_bits(cloud.positions[i]);
  }
};

// ---- the writer ------------------------------------------------------------------------------

std::string header_text(const PointCloud& c, const char* format, const char* index_type) {
  std::string s = fmt::format("ply\nformat {} 1.0\ncomment generated by cleanpath {}\nelement vertex {}\n",
                              format, CLEANPATH_VERSION, c.size());
  s += "property float x\nproperty float y\nproperty float z\n";
  if (c.has_normals()) s += "property float nx\nproperty float ny\nproperty float nz\n";
  if (c.has_colors()) s += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (c.has_intensity()) s += "property float intensity\n";
  if (c.is_mesh())
    s += fmt::format("element face {}\nproperty list uchar {} vertex_indices\n", c.faces.size(), index_type);
  s += "end_header\n";
  return s;
}

/// Writes `n` items in groups of fixed chunks: fill(b, e, out) renders items [b, e) into `out`
/// (room for max_item bytes each) and returns the bytes used. The chunks of a group are rendered
/// in parallel into buffers reused from group to group, then written in order.
template <class Fill>
void write_chunked(AtomicFile& f, std::size_t n, std::size_t chunk, std::size_t max_item, Fill fill) {
  const std::size_t chunks = chunk_count(n, chunk);
  const std::size_t group = std::min<std::size_t>(16, chunks);
  std::vector<std::unique_ptr<char[]>> buf(group);
  std::vector<std::size_t> used(group);
  for (auto& b : buf) b = std::make_unique_for_overwrite<char[]>(chunk * max_item);
  for (std::size_t g = 0; g < chunks; g += group) {
    const std::size_t ge = std::min(chunks, g + group);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(g, ge, 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t c = r.begin(); c < r.end(); ++c)
                          used[c - g] = fill(c * chunk, std::min(n, (c + 1) * chunk), buf[c - g].get());
                      });
    for (std::size_t c = g; c < ge; ++c) f.write(buf[c - g].get(), used[c - g]);
  }
}

template <bool Swap>
std::size_t encode_vertices(const PointCloud& c, std::size_t rec, std::size_t b, std::size_t e, char* out) {
  std::size_t o = 0;
  for (std::size_t i = b; i < e; ++i)
    for (int k = 0; k < 3; ++k)
      store<float>(out + (i - b) * rec + 4 * static_cast<std::size_t>(k), c.positions[i][k], Swap);
  o += 12;
  if (c.has_normals()) {
    for (std::size_t i = b; i < e; ++i)
      for (int k = 0; k < 3; ++k)
        store<float>(out + (i - b) * rec + o + 4 * static_cast<std::size_t>(k), c.normals[i][k], Swap);
    o += 12;
  }
  if (c.has_colors()) {
    for (std::size_t i = b; i < e; ++i) {
      char* p = out + (i - b) * rec + o;
      p[0] = static_cast<char>(c.colors[i].r);
      p[1] = static_cast<char>(c.colors[i].g);
      p[2] = static_cast<char>(c.colors[i].b);
    }
    o += 3;
  }
  if (c.has_intensity())
    for (std::size_t i = b; i < e; ++i) store<float>(out + (i - b) * rec + o, c.intensity[i], Swap);
  return (e - b) * rec;
}

template <bool Swap, class Index>
std::size_t encode_faces(const PointCloud& c, std::size_t b, std::size_t e, char* out) {
  for (std::size_t i = b; i < e; ++i) {
    char* p = out + (i - b) * 13;
    p[0] = 3;
    for (std::size_t k = 0; k < 3; ++k) store<Index>(p + 1 + 4 * k, static_cast<Index>(c.faces[i][k]), Swap);
  }
  return (e - b) * 13;
}

void write_binary(AtomicFile& f, const PointCloud& c, bool big, bool uint_index) {
  const bool swap = big == kNativeLittle;
  const std::size_t rec =
      12 + (c.has_normals() ? 12 : 0) + (c.has_colors() ? 3 : 0) + (c.has_intensity() ? 4 : 0);
  if (rec == 12 && !swap) {
    f.write(c.positions.data(), c.size() * 12);  // the file layout is the memory layout
  } else {
    write_chunked(f, c.size(), kChunk, rec, [&](std::size_t b, std::size_t e, char* out) {
      return swap ? encode_vertices<true>(c, rec, b, e, out) : encode_vertices<false>(c, rec, b, e, out);
    });
  }
  if (!c.is_mesh()) return;
  write_chunked(f, c.faces.size(), kChunk, 13, [&](std::size_t b, std::size_t e, char* out) {
    if (uint_index)
      return swap ? encode_faces<true, std::uint32_t>(c, b, e, out)
                  : encode_faces<false, std::uint32_t>(c, b, e, out);
    return swap ? encode_faces<true, std::int32_t>(c, b, e, out)
                : encode_faces<false, std::int32_t>(c, b, e, out);
  });
}

char* put(char* p, float v) { return std::to_chars(p, p + 32, v).ptr; }
char* put(char* p, unsigned v) { return std::to_chars(p, p + 16, v).ptr; }

void write_ascii(AtomicFile& f, const PointCloud& c) {
  write_chunked(f, c.size(), kChunk / 4, 10 * 32 + 3 * 4 + 1, [&](std::size_t b, std::size_t e, char* out) {
    char* p = out;
    for (std::size_t i = b; i < e; ++i) {
      p = put(p, c.positions[i].x());
      *p++ = ' ';
      p = put(p, c.positions[i].y());
      *p++ = ' ';
      p = put(p, c.positions[i].z());
      if (c.has_normals())
        for (int k = 0; k < 3; ++k) {
          *p++ = ' ';
          p = put(p, c.normals[i][k]);
        }
      if (c.has_colors())
        for (unsigned v : {unsigned{c.colors[i].r}, unsigned{c.colors[i].g}, unsigned{c.colors[i].b}}) {
          *p++ = ' ';
          p = put(p, v);
        }
      if (c.has_intensity()) {
        *p++ = ' ';
        p = put(p, c.intensity[i]);
      }
      *p++ = '\n';
    }
    return static_cast<std::size_t>(p - out);
  });
  write_chunked(f, c.faces.size(), kChunk / 4, 2 + 3 * 11 + 1, [&](std::size_t b, std::size_t e, char* out) {
    char* p = out;
    for (std::size_t i = b; i < e; ++i) {
      *p++ = '3';
      for (auto v : c.faces[i]) {
        *p++ = ' ';
        p = put(p, unsigned{v});
      }
      *p++ = '\n';
    }
    return static_cast<std::size_t>(p - out);
  });
}

}  // namespace

PointCloud read_ply(const fs::path& path, ReadReport* report, std::uint64_t max_points) {
  const MappedFile mf(path, stream_byte_limit(max_points));
  Reader rd(path, mf.view());
  rd.max_points = max_points;
  rd.read_header();
  if (rd.h.encoding == ply::Encoding::ascii)
    rd.read_ascii();
  else
    rd.read_binary();
  if (rd.nonfinite > 0) drop_non_finite(rd.cloud);
  if (report) {
    report->format = std::string("ply ") + ply::encoding_name(rd.h.encoding);
    report->fields.clear();
    for (const auto& p : rd.vertex->properties) report->fields.push_back(p.name);
    report->points_in_file = rd.vertex->count;
    report->non_finite_dropped = rd.nonfinite;
    report->faces_in_file = rd.faces_in_file;
  }
  return std::move(rd.cloud);
}

void write_ply(const fs::path& path, const PointCloud& cloud, Encoding encoding) {
  if (encoding == Encoding::binary_compressed)
    fail(path, "PLY has no compressed encoding (use ascii, binary or binary_big_endian)");
  if (!cloud.consistent())
    fail(path,
         "cannot write an inconsistent cloud (attribute sizes differ from the point count, or a face "
         "indexes a missing point)");
  const bool uint_index = cloud.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max());
  const char* format = encoding == Encoding::ascii               ? "ascii"
                       : encoding == Encoding::binary_big_endian ? "binary_big_endian"
                                                                 : "binary_little_endian";
  AtomicFile f(path);
  f.write(header_text(cloud, format, uint_index ? "uint" : "int"));
  if (encoding == Encoding::ascii)
    write_ascii(f, cloud);
  else
    write_binary(f, cloud, encoding == Encoding::binary_big_endian, uint_index);
  f.commit();
}

}  // namespace cleanpath
