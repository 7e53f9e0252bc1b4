// Triangle meshes: STL (ASCII and binary) and Wavefront OBJ. Both readers return a PointCloud with
// `faces`; read_cloud() then samples it (mesh_sample.cpp) unless the caller keeps the mesh.
//
// STL. Binary when the file is exactly 84 + 50 n bytes, n being the little-endian uint32 at byte 80
// (many binary files start with "solid" too, so the size decides); ASCII when it starts with
// "solid" and holds no binary bytes; anything else is an error naming the size mismatch. STL
// repeats every vertex per triangle: vertices are welded by exact bit equality of x, y, z (-0 and
// +0 are one value), numbered in order of first appearance, so the result is deterministic and
// faces share vertices. File normals are ignored (recomputed from the winding where needed).
// ReadReport::points_in_file is the number of distinct vertices.
//
// OBJ. Statements "v x y z [w]" or "v x y z r g b" (colours 0..1, or 0..255 when above 1) and
// "f" with v, v/vt, v//vn or v/vt/vn references; negative indices count back from the last
// vertex defined so far; polygons are fan-triangulated (v0 vk vk+1). Every other statement (vt,
// vn, o, g, s, usemtl, mtllib, l, p, ...) is ignored. A face may only use vertices defined above it.
// Limits: no line continuations ('\'), texture coordinates and vertex normals are not read.
#include "cleanpath/cloud/io.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/log.hpp"
#include "cloud/point_limit.hpp"
#include "text_number.hpp"

namespace cleanpath {
namespace fs = std::filesystem;

namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (std::tolower(static_cast<unsigned char>(a[k])) != std::tolower(static_cast<unsigned char>(b[k])))
      return false;
  return true;
}

std::uint32_t load_u32_le(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}
float load_f32_le(const unsigned char* p) { return std::bit_cast<float>(load_u32_le(p)); }
void store_u32_le(std::string& s, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) s += static_cast<char>((v >> (8 * k)) & 0xffu);
}
void store_f32_le(std::string& s, float v) { store_u32_le(s, std::bit_cast<std::uint32_t>(v)); }

/// Welds vertices by exact bit equality (-0 == +0), numbering them in order of first appearance.
/// Open addressing (linear probing) over indices into mesh.positions: no node per vertex.
class Welder {
 public:
  Welder(const fs::path& path, std::size_t expected) : path_(path) {
    std::size_t cap = 1024;
    while (cap < 2 * expected) cap *= 2;
    slots_.assign(cap, kEmpty);
  }
  std::uint32_t add(const Eigen::Vector3f& p, PointCloud& mesh) {
    const Key k = key(p);
    std::size_t i = hash(k) & (slots_.size() - 1);
    while (slots_[i] != kEmpty) {
      if (key(mesh.positions[slots_[i]]) == k) return slots_[i];
      i = (i + 1) & (slots_.size() - 1);
    }
    if (mesh.positions.size() >= kEmpty) fail(path_, "too many distinct vertices for 32-bit face indices");
    const auto id = static_cast<std::uint32_t>(mesh.positions.size());
    slots_[i] = id;
    mesh.positions.push_back(p);
    if (2 * mesh.positions.size() > slots_.size()) grow(mesh);
    return id;
  }

 private:
  using Key = std::array<std::uint32_t, 3>;
  static constexpr std::uint32_t kEmpty = 0xffffffffu;
  static Key key(const Eigen::Vector3f& p) {
    Key k;
    for (int d = 0; d < 3; ++d) k[d] = std::bit_cast<std::uint32_t>(p[d] == 0.0f ? 0.0f : p[d]);
    return k;
  }
  static std::size_t hash(const Key& k) {
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (auto v : k) {
      h ^= v;
      h *= 0xff51afd7ed558ccdull;
      h ^= h >> 32;
    }
    return static_cast<std::size_t>(h);
  }
  void grow(const PointCloud& mesh) {
    slots_.assign(slots_.size() * 2, kEmpty);
    for (std::uint32_t id = 0; id < mesh.positions.size(); ++id) {
      std::size_t i = hash(key(mesh.positions[id])) & (slots_.size() - 1);
      while (slots_[i] != kEmpty) i = (i + 1) & (slots_.size() - 1);
      slots_[i] = id;
    }
  }
  fs::path path_;
  std::vector<std::uint32_t> slots_;
};

/// True when `bytes` after the 80-byte header contain bytes no text file has.
bool looks_binary(std::span<const char> bytes) {
  const std::size_t end = std::min<std::size_t>(bytes.size(), 4096);
  for (std::size_t k = 0; k < end; ++k) {
    const unsigned char c = static_cast<unsigned char>(bytes[k]);
    if (c < 0x20 && !is_space(static_cast<char>(c))) return true;
  }
  return false;
}

PointCloud read_stl_binary(const fs::path& path, std::span<const char> bytes, std::uint32_t n) {
  PointCloud mesh;
  mesh.faces.reserve(n);
  Welder weld(path, static_cast<std::size_t>(n) / 2 + 16);  // closed meshes: ~n/2 vertices
  const auto* base = reinterpret_cast<const unsigned char*>(bytes.data());
  for (std::uint32_t t = 0; t < n; ++t) {
    const unsigned char* rec = base + 84 + 50 * static_cast<std::size_t>(t);
    Triangle tri;
    for (int v = 0; v < 3; ++v) {
      const unsigned char* q = rec + 12 + 12 * v;
      tri[v] = weld.add(Eigen::Vector3f(load_f32_le(q), load_f32_le(q + 4), load_f32_le(q + 8)), mesh);
    }
    mesh.faces.push_back(tri);
  }
  return mesh;
}

/// Tokens of an ASCII STL with their line numbers.
class Lexer {
 public:
  explicit Lexer(std::string_view t) : t_(t) {}
  /// Next token, or empty at the end.
  std::string_view next() {
    while (pos_ < t_.size() && is_space(t_[pos_])) {
      if (t_[pos_] == '\n') ++line_;
      ++pos_;
    }
    const std::size_t s = pos_;
    while (pos_ < t_.size() && !is_space(t_[pos_])) ++pos_;
    tok_line_ = line_;
    return t_.substr(s, pos_ - s);
  }
  void skip_line() {
    while (pos_ < t_.size() && t_[pos_] != '\n') ++pos_;
  }
  std::uint64_t line() const { return tok_line_; }
  std::uint64_t current_line() const { return line_; }

 private:
  std::string_view t_;
  std::size_t pos_ = 0;
  std::uint64_t line_ = 1, tok_line_ = 1;
};

PointCloud read_stl_ascii(const fs::path& path, std::string_view text, std::uint64_t max_points) {
  PointCloud mesh;
  Welder weld(path, text.size() / 256);
  Lexer lx(text);
  auto expect = [&](std::string_view tok, const char* want, const char* what) {
    if (tok.empty())
      fail(path, std::string("unexpected end of file ") + what + " (truncated?)", Location::line(lx.line()));
    if (!iequals(tok, want))
      fail(path, std::string("expected '") + want + "' " + what + ", found " + quote(tok, 40),
           Location::line(lx.line()));
  };
  auto number = [&](const char* what) {
    const std::string_view tok = lx.next();
    float v;
    if (tok.empty())
      fail(path, std::string("unexpected end of file in ") + what + " (truncated?)", Location::line(lx.line()));
    if (!textnum::parse_float(tok, v))
      fail(path, "bad number " + quote(tok, 40) + " in " + what, Location::line(lx.line()));
    return v;
  };

  expect(lx.next(), "solid", "at the start");
  lx.skip_line();  // the solid's name
  std::vector<std::uint32_t> loop;
  while (true) {
    const std::string_view tok = lx.next();
    if (tok.empty())
      fail(path, "ends without 'endsolid' (truncated?)", Location::line(lx.current_line()));
    if (iequals(tok, "endsolid")) {
      lx.skip_line();
      const std::string_view more = lx.next();
      if (more.empty()) break;
      expect(more, "solid", "after 'endsolid'");  // several solids in one file
      lx.skip_line();
      continue;
    }
    expect(tok, "facet", "(or 'endsolid')");
    expect(lx.next(), "normal", "after 'facet'");
    for (int d = 0; d < 3; ++d) number("a facet normal");
    expect(lx.next(), "outer", "after the facet normal");
    expect(lx.next(), "loop", "after 'outer'");
    loop.clear();
    std::string_view v = lx.next();
    const std::uint64_t loop_line = lx.line();
    while (iequals(v, "vertex")) {
      Eigen::Vector3f p;
      for (int d = 0; d < 3; ++d) p[d] = number("a vertex");
      loop.push_back(weld.add(p, mesh));
      check_point_limit(path, mesh.positions.size(), max_points, "the file holds at least", "vertices",
                        Location::line(lx.line()));
      v = lx.next();
    }
    expect(v, "endloop", "after the vertices");
    if (loop.size() < 3)
      fail(path, "facet with " + std::to_string(loop.size()) + " vertices (need 3)", Location::line(loop_line));
    for (std::size_t k = 1; k + 1 < loop.size(); ++k) mesh.faces.push_back({loop[0], loop[k], loop[k + 1]});
    expect(lx.next(), "endfacet", "after 'endloop'");
  }
  return mesh;
}

void finish_mesh(const fs::path&, PointCloud& mesh, ReadReport* report, std::string format,
                 std::vector<std::string> fields) {
  const std::uint64_t points = mesh.positions.size();
  const std::uint64_t faces = mesh.faces.size();
  const std::size_t dropped = drop_non_finite(mesh);
  if (report) {
    report->format = std::move(format);
    report->fields = std::move(fields);
    report->points_in_file = points;
    report->faces_in_file = faces;
    report->non_finite_dropped = dropped;
  }
}

Eigen::Vector3f face_normal(const PointCloud& mesh, const Triangle& f) {
  const Eigen::Vector3d a = mesh.positions[f[0]].cast<double>();
  const Eigen::Vector3d n =
      (mesh.positions[f[1]].cast<double>() - a).cross(mesh.positions[f[2]].cast<double>() - a);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3f((n / len).cast<float>()) : Eigen::Vector3f::Zero();
}

void check_writable_mesh(const fs::path& path, const PointCloud& mesh, const char* format) {
  if (!mesh.consistent()) fail(path, "cannot write: the mesh's faces or attributes do not match its points");
  if (!mesh.is_mesh())
    fail(path, std::string("cannot write ") + format + ": the cloud has no faces (" + format +
                   " holds triangle meshes)");
}

}  // namespace

PointCloud read_stl(const fs::path& path, ReadReport* report, std::uint64_t max_points) {
  const MappedFile file(path, stream_byte_limit(max_points));
  const auto bytes = file.bytes();
  const std::uint64_t size = bytes.size();
  std::uint32_t n = 0;
  std::uint64_t expected = 0;
  if (size >= 84) {
    n = load_u32_le(reinterpret_cast<const unsigned char*>(bytes.data()) + 80);
    expected = 84 + 50 * static_cast<std::uint64_t>(n);
  }
  if (size >= 84 && expected == size) {
    check_point_limit(path, n, max_points, "the header declares", "triangles", Location::byte(80));
    PointCloud mesh = read_stl_binary(path, bytes, n);
    finish_mesh(path, mesh, report, "stl binary", {"x", "y", "z"});
    return mesh;
  }
  std::string_view text = file.view();
  const std::size_t bom = text.starts_with("\xEF\xBB\xBF") ? 3 : 0;  // UTF-8 byte-order mark
  std::size_t k = bom;
  while (k < text.size() && is_space(text[k])) ++k;
  const bool solid = text.size() - k >= 5 && iequals(text.substr(k, 5), "solid");
  const bool binary_bytes = size > 80 && looks_binary(bytes.subspan(80));
  if (!solid || binary_bytes) {
    if (size < 84)
      fail(path, "not an STL file: " + std::to_string(size) +
                     " bytes, too short for a binary STL (84-byte header) and not ASCII ('solid ...')",
           Location::byte(size));
    if (!solid && !binary_bytes)
      fail(path, "not an STL file: text that does not start with 'solid'", Location::byte(k));
    fail(path, "truncated or inconsistent binary STL: the header declares " + std::to_string(n) +
                   " triangles (" + std::to_string(expected) + " bytes) but the file has " +
                   std::to_string(size) + " bytes",
         Location::byte(80));
  }
  PointCloud mesh = read_stl_ascii(path, text.substr(bom), max_points);
  finish_mesh(path, mesh, report, "stl ascii", {"x", "y", "z"});
  return mesh;
}

void write_stl(const fs::path& path, const PointCloud& mesh, Encoding encoding) {
  check_writable_mesh(path, mesh, "STL");
  AtomicFile out(path);
  std::string s;
  if (encoding == Encoding::ascii) {
    s = "solid cleanpath\n";
    for (const auto& f : mesh.faces) {
      const Eigen::Vector3f n = face_normal(mesh, f);
      s += "  facet normal";
      for (int d = 0; d < 3; ++d) {
        s += ' ';
        textnum::append_float(s, n[d]);
      }
      s += "\n    outer loop\n";
      for (auto v : f) {
        s += "      vertex";
        for (int d = 0; d < 3; ++d) {
          s += ' ';
          textnum::append_float(s, mesh.positions[v][d]);
        }
        s += '\n';
      }
      s += "    endloop\n  endfacet\n";
      if (s.size() > (1u << 20)) {
        out.write(s);
        s.clear();
      }
    }
    s += "endsolid cleanpath\n";
  } else {  // binary (little-endian by definition of the format)
    if (mesh.faces.size() > std::numeric_limits<std::uint32_t>::max())
      fail(path, "too many faces for a binary STL (at most 2^32 - 1)");
    std::string header = "binary STL written by cleanpath (units: as the file says)";
    header.resize(80, ' ');
    s = header;
    store_u32_le(s, static_cast<std::uint32_t>(mesh.faces.size()));
    for (const auto& f : mesh.faces) {
      const Eigen::Vector3f n = face_normal(mesh, f);
      for (int d = 0; d < 3; ++d) store_f32_le(s, n[d]);
      for (auto v : f)
        for (int d = 0; d < 3; ++d) store_f32_le(s, mesh.positions[v][d]);
      s += '\0';
      s += '\0';
      if (s.size() > (1u << 20)) {
        out.write(s);
        s.clear();
      }
    }
  }
  out.write(s);
  out.commit();
}

PointCloud read_obj(const fs::path& path, ReadReport* report, std::uint64_t max_points) {
  const MappedFile file(path, stream_byte_limit(max_points));
  const std::string_view text = file.view();
  if (text.empty()) fail(path, "empty file (0 bytes), not an OBJ mesh");
  PointCloud mesh;
  std::vector<Rgb> colors;
  std::size_t with_color = 0;
  std::vector<std::string_view> tok;
  std::vector<std::uint32_t> poly;
  std::size_t pos = text.starts_with("\xEF\xBB\xBF") ? 3 : 0;  // UTF-8 BOM
  std::uint64_t ln = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t line_start = pos;
    std::string_view line = text.substr(pos, (nl == std::string_view::npos ? text.size() : nl) - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++ln;
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    tok.clear();
    for (std::size_t k = 0;;) {
      while (k < line.size() && is_space(line[k])) ++k;
      if (k == line.size()) break;
      const std::size_t s = k;
      while (k < line.size() && !is_space(line[k])) ++k;
      tok.push_back(line.substr(s, k - s));
    }
    if (tok.empty()) continue;
    for (std::size_t k = 0; k < line.size() && k < 4096; ++k)
      if (line[k] == '\0') fail(path, "binary data in an OBJ file", Location::byte(line_start + k));

    if (tok[0] == "v") {
      if (tok.size() < 4) fail(path, "vertex with fewer than 3 coordinates", Location::line(ln));
      float val[6] = {};
      const std::size_t nv = std::min<std::size_t>(tok.size() - 1, 6);
      for (std::size_t k = 0; k < nv; ++k)
        if (!textnum::parse_float(tok[k + 1], val[k]))
          fail(path, "bad number " + quote(tok[k + 1], 40) + " in a vertex", Location::line(ln));
      mesh.positions.emplace_back(val[0], val[1], val[2]);
      Rgb c;
      if (nv == 6) {
        ++with_color;
        const bool unit = val[3] <= 1.0f && val[4] <= 1.0f && val[5] <= 1.0f;
        std::uint8_t* ch[3] = {&c.r, &c.g, &c.b};
        for (int k = 0; k < 3; ++k) {
          const float v = unit ? val[3 + k] * 255.0f : val[3 + k];
          if (!(v >= 0.0f && v <= 255.0f))
            fail(path, "vertex colour " + quote(tok[4 + k], 40) + " outside 0..1 (or 0..255)",
                 Location::line(ln));
          *ch[k] = static_cast<std::uint8_t>(std::lround(v));
        }
      }
      colors.push_back(c);
      check_point_limit(path, mesh.positions.size(), max_points, "the file holds at least", "vertices",
                        Location::line(ln));
      if (mesh.positions.size() > std::numeric_limits<std::uint32_t>::max())
        fail(path, "too many vertices for 32-bit face indices", Location::line(ln));
    } else if (tok[0] == "f") {
      if (tok.size() < 4)
        fail(path, "face with " + std::to_string(tok.size() - 1) + " vertices (need at least 3)",
             Location::line(ln));
      poly.clear();
      const long long nv = static_cast<long long>(mesh.positions.size());
      for (std::size_t k = 1; k < tok.size(); ++k) {
        const std::string_view ref = tok[k];
        const std::size_t slash = ref.find('/');
        long long idx = 0;
        if (!textnum::parse_int(ref.substr(0, slash), idx))
          fail(path, "bad vertex reference " + quote(ref, 40) + " in a face", Location::line(ln));
        if (slash != std::string_view::npos) {  // v/vt, v//vn, v/vt/vn: check the forms, ignore the values
          const std::string_view rest = ref.substr(slash + 1);
          const std::size_t s2 = rest.find('/');
          const std::string_view vt = rest.substr(0, s2);
          const std::string_view vn = s2 == std::string_view::npos ? std::string_view() : rest.substr(s2 + 1);
          long long dummy = 0;
          if ((!vt.empty() && !textnum::parse_int(vt, dummy)) ||
              (s2 != std::string_view::npos && !textnum::parse_int(vn, dummy)) ||
              (vt.empty() && s2 == std::string_view::npos))
            fail(path, "bad vertex reference " + quote(ref, 40) + " in a face", Location::line(ln));
        }
        const long long v0 = idx > 0 ? idx - 1 : nv + idx;  // negative: relative to the last vertex
        if (idx == 0 || v0 < 0 || v0 >= nv)
          fail(path, "face refers to vertex " + std::to_string(idx) + " but " + std::to_string(nv) +
                         " vertices are defined above it",
               Location::line(ln));
        poly.push_back(static_cast<std::uint32_t>(v0));
      }
      for (std::size_t k = 1; k + 1 < poly.size(); ++k) mesh.faces.push_back({poly[0], poly[k], poly[k + 1]});
    }
    // Every other statement (vt, vn, vp, o, g, s, usemtl, mtllib, l, p, ...) is ignored.
  }
  std::vector<std::string> fields{"x", "y", "z"};
  if (with_color == mesh.positions.size() && with_color > 0) {
    mesh.colors = std::move(colors);
    fields.insert(fields.end(), {"r", "g", "b"});
  } else if (with_color > 0) {
    log::warn("{}: only {} of {} vertices have colours; colours ignored", path.string(), with_color,
              mesh.positions.size());
  }
  finish_mesh(path, mesh, report, "obj", std::move(fields));
  return mesh;
}

void write_obj(const fs::path& path, const PointCloud& mesh) {
  if (!mesh.consistent()) fail(path, "cannot write: the mesh's faces or attributes do not match its points");
  AtomicFile out(path);
  std::string s = "# written by cleanpath\n";
  const bool col = mesh.has_colors(), nrm = mesh.has_normals();
  auto flush = [&] {
    if (s.size() > (1u << 20)) {
      out.write(s);
      s.clear();
    }
  };
  for (std::size_t i = 0; i < mesh.size(); ++i) {
    s += 'v';
    for (int d = 0; d < 3; ++d) {
      s += ' ';
      textnum::append_float(s, mesh.positions[i][d]);
    }
    if (col) {
      for (std::uint8_t c : {mesh.colors[i].r, mesh.colors[i].g, mesh.colors[i].b}) {
        s += ' ';
        textnum::append_float(s, static_cast<float>(c) / 255.0f);
      }
    }
    s += '\n';
    flush();
  }
  if (nrm) {
    for (std::size_t i = 0; i < mesh.size(); ++i) {
      s += "vn";
      for (int d = 0; d < 3; ++d) {
        s += ' ';
        textnum::append_float(s, mesh.normals[i][d]);
      }
      s += '\n';
      flush();
    }
  }
  for (const auto& f : mesh.faces) {
    s += 'f';
    for (auto v : f) {
      s += ' ';
      textnum::append_uint(s, v + 1ull);
      if (nrm) {
        s += "//";
        textnum::append_uint(s, v + 1ull);
      }
    }
    s += '\n';
    flush();
  }
  out.write(s);
  out.commit();
}

}  // namespace cleanpath
