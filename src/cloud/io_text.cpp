// Text point files: XYZ, CSV and Leica PTS (one point per line).
//
// Reading. Fields are separated by any run of spaces, tabs, commas or semicolons (so "1, 2, 3" and
// "1;2;3" both work; an empty CSV field is not a value, it only separates). Blank lines and lines
// starting with '#' or '//' are skipped. Before the data there may be
//  - a header line: the first non-comment line, when none of its fields is a number; its names
//    (x y z r/red g/green b/blue i/intensity nx/normal_x ny nz, anything else skipped) become the
//    column map;
//  - a comment header: the last comment line before the data, when it names x, y and z and has as
//    many names as the data has columns (our writer's "# x y z ..." and CloudCompare's "//X,Y,Z");
//  - a Leica PTS count: a first line holding one integer. In PTS mode every later line holding a
//    single integer starts another scan block; a total that disagrees with the records is warned.
// TextReadOptions::columns overrides every header. Without any: 3 columns x y z; 4 x y z i;
// 6 x y z r g b; 7 x y z r g b i (x y z i r g b for PTS); other counts read x y z and ignore the
// rest, with a warning. Every data line must have as many fields as the first. Colours are 0..255;
// a value written with a '.' and within 0..1 is scaled by 255.
//
// Parsing is parallel and deterministic: the data is cut after the first newline that follows each
// multiple of kChunkBytes (a split that depends only on the bytes), chunks are parsed with
// std::from_chars on oneTBB workers and concatenated in chunk order. The first bad line in file
// order is reported with its exact 1-based line number.
// A UTF-8 byte-order mark (spreadsheet CSV exports) is skipped.
// Decimal commas ("1,5;2,5;3,5", "1,5 2,5 3,5") are detected on the first data line and on any
// line that fails, and refused with a message saying so (read as separators they would shift the
// columns silently).
// Limits: no quoted fields, no decimal commas, no inline trailing comments.
#include "cleanpath/cloud/io.hpp"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <optional>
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

constexpr std::size_t kChunkBytes = 256 * 1024;   // parse unit of the reader
constexpr std::size_t kWriteChunk = 1 << 16;      // points formatted per task by the writer
constexpr std::size_t kMaxHeaderLine = 1 << 20;   // longest line accepted up to the first point

enum class Col : std::uint8_t { skip, x, y, z, r, g, b, i, nx, ny, nz };

bool is_sep(char c) {
  return c == ' ' || c == '\t' || c == ',' || c == ';' || c == '\r' || c == '\v' || c == '\f';
}
bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string lower(std::string_view s) {
  std::string r(s);
  std::transform(r.begin(), r.end(), r.begin(), [](unsigned char c) { return std::tolower(c); });
  return r;
}

std::optional<Col> column_named(std::string_view raw) {
  std::string n = lower(raw);
  if (n.size() >= 2 && (n.front() == '"' || n.front() == '\'') && n.back() == n.front())
    n = n.substr(1, n.size() - 2);
  if (n == "x") return Col::x;
  if (n == "y") return Col::y;
  if (n == "z") return Col::z;
  if (n == "r" || n == "red") return Col::r;
  if (n == "g" || n == "green") return Col::g;
  if (n == "b" || n == "blue") return Col::b;
  if (n == "i" || n == "intensity") return Col::i;
  if (n == "nx" || n == "normal_x") return Col::nx;
  if (n == "ny" || n == "normal_y") return Col::ny;
  if (n == "nz" || n == "normal_z") return Col::nz;
  if (n == "_") return Col::skip;
  return std::nullopt;
}

const char* column_name(Col c) {
  switch (c) {
    case Col::skip: return "_";
    case Col::x: return "x";
    case Col::y: return "y";
    case Col::z: return "z";
    case Col::r: return "r";
    case Col::g: return "g";
    case Col::b: return "b";
    case Col::i: return "i";
    case Col::nx: return "nx";
    case Col::ny: return "ny";
    case Col::nz: return "nz";
  }
  return "?";
}

bool blank_or_comment(std::string_view line) {
  std::size_t k = 0;
  while (k < line.size() && is_space(line[k])) ++k;
  if (k == line.size()) return true;
  if (line[k] == '#') return true;
  return line[k] == '/' && k + 1 < line.size() && line[k + 1] == '/';
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t k = 0;
  while (true) {
    while (k < line.size() && is_sep(line[k])) ++k;
    if (k == line.size()) break;
    const std::size_t s = k;
    while (k < line.size() && !is_sep(line[k])) ++k;
    out.push_back(line.substr(s, k - s));
  }
  return out;
}

/// The first field of `line` written with a decimal comma ("1,5;2,5;3,5" or "1,5 2,5 3,5", as
/// spreadsheets in many European locales export), or empty. Such a line has at least two fields
/// separated by blanks or semicolons, each a number with at most one comma, between two digits; a
/// comma-separated line ("1,2,3", "1, 2, 3", "1.5,2.5") is not one.
std::string_view decimal_comma(std::string_view line) {
  const auto other_sep = [](char c) { return c != ',' && is_sep(c); };
  std::string_view found;
  std::size_t fields = 0, k = 0;
  while (true) {
    while (k < line.size() && other_sep(line[k])) ++k;
    if (k == line.size()) break;
    const std::size_t s = k;
    while (k < line.size() && !other_sep(line[k])) ++k;
    const std::string_view tok = line.substr(s, k - s);
    ++fields;
    const std::size_t c = tok.find(',');
    if (c == std::string_view::npos) {
      if (!textnum::is_number(tok)) return {};
      continue;
    }
    const auto digit = [](char ch) { return ch >= '0' && ch <= '9'; };
    if (tok.find(',', c + 1) != std::string_view::npos || c == 0 || c + 1 == tok.size() ||
        !digit(tok[c - 1]) || !digit(tok[c + 1]))
      return {};
    std::string dotted(tok);
    dotted[c] = '.';
    if (!textnum::is_number(dotted)) return {};
    if (found.empty()) found = tok;
  }
  return fields >= 2 ? found : std::string_view{};
}

[[noreturn]] void fail_decimal_comma(const fs::path& path, std::uint64_t line, std::string_view tok) {
  fail(path, fmt::format("decimal commas are not supported (line {}: {}); export with a decimal point", line,
                         quote(tok, 40)));
}

/// The fields of a comment line, its '#' / '//' marks removed.
std::vector<std::string_view> comment_fields(std::string_view line) {
  std::size_t k = 0;
  while (k < line.size() && (is_space(line[k]) || line[k] == '#' || line[k] == '/')) ++k;
  return split(line.substr(k));
}

/// Meaning of the first cols.size() fields of a line; later fields are ignored.
struct ColumnMap {
  std::vector<Col> cols;
  std::size_t needed = 0;  ///< a line must have at least this many fields (last used column + 1)
  bool normals = false, colors = false, intensity = false;
  std::string source;      ///< where the map came from, for messages
};

/// Validates a map: x, y and z exactly once, no column twice, normals and colours complete.
ColumnMap make_map(const fs::path& path, std::vector<Col> cols, std::string source, Location where) {
  ColumnMap m;
  m.source = std::move(source);
  int count[11] = {};
  for (std::size_t k = 0; k < cols.size(); ++k) {
    const Col c = cols[k];
    if (c == Col::skip) continue;
    if (++count[static_cast<int>(c)] > 1)
      fail(path, "column '" + std::string(column_name(c)) + "' appears twice in " + m.source, where);
    m.needed = k + 1;
  }
  auto has = [&](Col c) { return count[static_cast<int>(c)] == 1; };
  if (!has(Col::x) || !has(Col::y) || !has(Col::z))
    fail(path, m.source + " does not name all of x, y and z columns (give --columns, e.g. x,y,z)", where);
  const int nn = has(Col::nx) + has(Col::ny) + has(Col::nz);
  if (nn != 0 && nn != 3) fail(path, m.source + " names some but not all of nx, ny, nz", where);
  const int nc = has(Col::r) + has(Col::g) + has(Col::b);
  if (nc != 0 && nc != 3) fail(path, m.source + " names some but not all of r, g, b", where);
  m.normals = nn == 3;
  m.colors = nc == 3;
  m.intensity = has(Col::i);
  m.cols = std::move(cols);
  return m;
}

bool to_colour(std::string_view tok, float v, std::uint8_t& out) {
  if (!(v >= 0.0f)) return false;  // also NaN
  if (v <= 1.0f && tok.find('.') != std::string_view::npos) v *= 255.0f;
  if (v > 255.0f) return false;
  out = static_cast<std::uint8_t>(std::lround(v));
  return true;
}

struct ChunkOut {
  std::vector<Eigen::Vector3f> pos, nrm;
  std::vector<Rgb> col;
  std::vector<float> inten;
  std::uint64_t lines = 0, records = 0, non_finite = 0, pts_declared = 0;
  bool failed = false;
  std::uint64_t fail_line = 0;  ///< 1-based within the chunk
  std::string fail_msg;
  std::string_view decimal_comma;  ///< the failing line's decimal-comma field, if it has one
};

/// Parses whole lines `text`; stops at the first bad line.
void parse_chunk(std::string_view text, const ColumnMap& m, std::size_t ncols, bool pts,
                 ChunkOut& out) {
  const char* p = text.data();
  const char* const end = p + text.size();
  const std::size_t nmap = m.cols.size();
  std::string_view line;
  auto bad = [&](std::string msg) {
    out.failed = true;
    out.fail_line = out.lines;
    out.fail_msg = std::move(msg);
    out.decimal_comma = decimal_comma(line);  // the real reason when the line has one
  };
  while (p < end) {
    const char* nl = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    const char* le = nl ? nl : end;
    ++out.lines;
    line = std::string_view(p, static_cast<std::size_t>(le - p));
    p = nl ? nl + 1 : end;
    if (blank_or_comment(line)) continue;

    Eigen::Vector3f pos = Eigen::Vector3f::Zero(), nrm = Eigen::Vector3f::Zero();
    Rgb rgb;
    float inten = 0.0f;
    std::size_t f = 0;
    std::string_view first;
    const char* q = line.data();
    const char* const qe = q + line.size();
    while (true) {
      while (q < qe && is_sep(*q)) ++q;
      if (q == qe) break;
      const char* ts = q;
      while (q < qe && !is_sep(*q)) ++q;
      const std::string_view tok(ts, static_cast<std::size_t>(q - ts));
      if (f == 0) first = tok;
      if (f < nmap && m.cols[f] != Col::skip) {
        float v;
        if (!textnum::parse_float(tok, v))
          return bad("bad number " + quote(tok, 40) + " in column " + std::to_string(f + 1) + " (" +
                     column_name(m.cols[f]) + ")");
        switch (m.cols[f]) {
          case Col::x: pos.x() = v; break;
          case Col::y: pos.y() = v; break;
          case Col::z: pos.z() = v; break;
          case Col::nx: nrm.x() = v; break;
          case Col::ny: nrm.y() = v; break;
          case Col::nz: nrm.z() = v; break;
          case Col::i: inten = v; break;
          case Col::r:
          case Col::g:
          case Col::b: {
            std::uint8_t c8 = 0;
            if (!to_colour(tok, v, c8))
              return bad("colour value " + quote(tok, 40) + " in column " + std::to_string(f + 1) +
                         " is outside 0..255 (or 0.0..1.0)");
            (m.cols[f] == Col::r ? rgb.r : m.cols[f] == Col::g ? rgb.g : rgb.b) = c8;
            break;
          }
          case Col::skip: break;
        }
      }
      ++f;
    }
    std::uint64_t declared = 0;
    if (pts && f == 1 && textnum::parse_count(first, declared)) {  // next PTS scan block
      out.pts_declared += declared;
      continue;
    }
    if (f != ncols)
      return bad("inconsistent column count: " + std::to_string(f) + " fields, but the first data line has " +
                 std::to_string(ncols));
    ++out.records;
    if (!pos.allFinite()) {
      ++out.non_finite;
      continue;
    }
    out.pos.push_back(pos);
    if (m.normals) out.nrm.push_back(nrm);
    if (m.colors) out.col.push_back(rgb);
    if (m.intensity) out.inten.push_back(inten);
  }
}

template <typename T>
void gather(std::vector<T>& dst, const std::vector<ChunkOut>& chunks,
            const std::vector<std::size_t>& offset, std::vector<T> ChunkOut::*member) {
  dst.resize(offset.back());
  tbb::parallel_for(std::size_t{0}, chunks.size(), [&](std::size_t k) {
    const auto& src = chunks[k].*member;
    std::copy(src.begin(), src.end(), dst.begin() + static_cast<std::ptrdiff_t>(offset[k]));
  });
}

}  // namespace

PointCloud read_text(const fs::path& path, const TextReadOptions& options, ReadReport* report,
                     std::uint64_t max_points) {
  const MappedFile file(path, stream_byte_limit(max_points));
  const std::string_view text = file.view();
  if (text.empty()) fail(path, "empty file (0 bytes), not a point file");
  std::string ext = lower(path.extension().string());

  // ---- Prelude (sequential): comment header, header line, PTS count, first data line. -------
  std::size_t pos = text.starts_with("\xEF\xBB\xBF") ? 3 : 0, data_start = text.size();  // UTF-8 BOM
  std::uint64_t ln = 0, first_data_line = 0, header_line = 0;
  std::vector<std::string_view> header, last_comment, first_fields;
  std::string_view first_line;
  bool pts = false, seen_first = false, found = false;
  std::uint64_t pts_declared = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t le = nl == std::string_view::npos ? text.size() : nl;
    const std::size_t next = nl == std::string_view::npos ? text.size() : nl + 1;
    const std::string_view line = text.substr(pos, le - pos);
    ++ln;
    if (line.size() > kMaxHeaderLine)
      fail(path, "line of " + std::to_string(line.size()) + " bytes before the first point; not a text point file?",
           Location::line(ln));
    for (std::size_t k = 0; k < line.size(); ++k) {
      const unsigned char c = static_cast<unsigned char>(line[k]);
      if (c < 0x20 && !is_space(static_cast<char>(c)))
        fail(path, "binary data in a text point file (is the format right?)", Location::byte(pos + k));
      if (k >= 4096) break;  // enough to tell text from binary
    }
    if (blank_or_comment(line)) {
      if (line.find_first_not_of(" \t\r\v\f") != std::string_view::npos)  // a comment, not blank
        last_comment = comment_fields(line);
      pos = next;
      continue;
    }
    std::vector<std::string_view> fields = split(line);
    if (!seen_first) {
      seen_first = true;
      std::uint64_t n = 0;
      if (fields.size() == 1 && textnum::parse_count(fields[0], n)) {
        pts = true;
        pts_declared = n;
        check_point_limit(path, n, max_points, "the PTS header declares", "points", Location::line(ln));
        pos = next;
        continue;
      }
      if (std::none_of(fields.begin(), fields.end(), textnum::is_number)) {
        header = std::move(fields);
        header_line = ln;
        pos = next;
        continue;
      }
    }
    if (const std::string_view dc = decimal_comma(line); !dc.empty()) fail_decimal_comma(path, ln, dc);
    data_start = pos;
    first_data_line = ln;
    first_fields = std::move(fields);
    first_line = line;
    found = true;
    break;
  }
  if (ext == ".pts") pts = true;
  const std::size_t ncols = first_fields.size();

  // ---- Column map. --------------------------------------------------------------------------
  ColumnMap map;
  if (!options.columns.empty()) {
    std::vector<Col> cols;
    for (const auto& name : options.columns) {
      const auto c = column_named(name);
      if (!c)
        fail(path, "unknown column name " + quote(name) +
                       " in the column list (expected x, y, z, r, g, b, i, nx, ny, nz or _)");
      cols.push_back(*c);
    }
    map = make_map(path, std::move(cols), "the column list", {});
  } else if (!header.empty()) {
    std::vector<Col> cols;
    for (auto name : header) cols.push_back(column_named(name).value_or(Col::skip));
    map = make_map(path, std::move(cols), "the header line", Location::line(header_line));
  } else if (found && last_comment.size() == ncols &&
             std::count_if(last_comment.begin(), last_comment.end(), [](std::string_view s) {
               const auto c = column_named(s);
               return c && (*c == Col::x || *c == Col::y || *c == Col::z);
             }) == 3) {
    std::vector<Col> cols;
    for (auto name : last_comment) cols.push_back(column_named(name).value_or(Col::skip));
    map = make_map(path, std::move(cols), "the comment header", {});
  } else if (found) {
    using C = Col;
    std::vector<Col> cols;
    switch (ncols) {
      case 0: case 1: case 2:
        fail(path, "too few columns: " + std::to_string(ncols) + " (need at least x y z)",
             Location::line(first_data_line));
      case 3: cols = {C::x, C::y, C::z}; break;
      case 4: cols = {C::x, C::y, C::z, C::i}; break;
      case 6: cols = {C::x, C::y, C::z, C::r, C::g, C::b}; break;
      case 7:
        cols = pts ? std::vector<Col>{C::x, C::y, C::z, C::i, C::r, C::g, C::b}
                   : std::vector<Col>{C::x, C::y, C::z, C::r, C::g, C::b, C::i};
        break;
      default:
        cols = {C::x, C::y, C::z};
        log::warn("{}: {} columns per line; reading the first three as x y z and ignoring the rest "
                  "(give --columns to use them)", path.string(), ncols);
    }
    map = make_map(path, std::move(cols), "the default column map", {});
  }
  if (found && ncols < map.needed) {
    std::string want;
    for (std::size_t k = 0; k < map.needed; ++k) want += std::string(k ? " " : "") + column_name(map.cols[k]);
    fail(path, "too few columns: " + std::to_string(ncols) + ", but " + map.source + " needs " +
                   std::to_string(map.needed) + " (" + want + ")",
         Location::line(first_data_line));
  }

  // ---- Parallel parse of fixed, data-determined chunks. ---------------------------------------
  std::vector<std::size_t> bounds{data_start};
  while (bounds.back() < text.size()) {
    const std::size_t b = bounds.back();
    std::size_t e = text.size();
    if (text.size() - b > kChunkBytes) {
      const std::size_t nl = text.find('\n', b + kChunkBytes);
      e = nl == std::string_view::npos ? text.size() : nl + 1;
    }
    bounds.push_back(e);
  }
  const std::size_t nchunks = bounds.size() - 1;
  std::vector<ChunkOut> chunks(nchunks);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nchunks, 1),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t k = r.begin(); k < r.end(); ++k)
                        parse_chunk(text.substr(bounds[k], bounds[k + 1] - bounds[k]), map, ncols,
                                    pts, chunks[k]);
                    });

  std::uint64_t line_before = first_data_line, records = 0, non_finite = 0;
  std::vector<std::size_t> offset{0};
  for (const auto& c : chunks) {
    if (c.failed) {
      const std::uint64_t at = line_before + c.fail_line - 1;
      if (!c.decimal_comma.empty()) fail_decimal_comma(path, at, c.decimal_comma);
      fail(path, c.fail_msg, Location::line(at));
    }
    line_before += c.lines;
    records += c.records;
    non_finite += c.non_finite;
    pts_declared += c.pts_declared;
    offset.push_back(offset.back() + c.pos.size());
  }
  check_point_limit(path, records, max_points, "the file holds", "points");
  // Fewer records than the PTS count(s) declare: the file was cut short (or a block lost). More
  // is only odd (a count left stale by an edit): warn.
  if (pts && found && pts_declared > records)
    fail(path, fmt::format("truncated: the PTS header(s) declare {} points but the file holds {}", pts_declared,
                           records));
  if (pts && found && pts_declared != records && pts_declared != 0)
    log::warn("{}: the PTS header(s) declare {} points but the file holds {}", path.string(),
              pts_declared, records);

  PointCloud cloud;
  gather(cloud.positions, chunks, offset, &ChunkOut::pos);
  if (map.normals) gather(cloud.normals, chunks, offset, &ChunkOut::nrm);
  if (map.colors) {
    cloud.colors.resize(offset.back());
    tbb::parallel_for(std::size_t{0}, nchunks, [&](std::size_t k) {
      std::copy(chunks[k].col.begin(), chunks[k].col.end(),
                cloud.colors.begin() + static_cast<std::ptrdiff_t>(offset[k]));
    });
  }
  if (map.intensity) gather(cloud.intensity, chunks, offset, &ChunkOut::inten);

  if (report) {
    const bool commas = found && first_line.find(',') != std::string_view::npos;
    report->format = pts ? "pts" : (ext == ".csv" || commas) ? "csv" : "xyz";
    report->fields.clear();
    for (std::size_t k = 0; k < ncols; ++k)
      report->fields.push_back(k < map.cols.size() ? column_name(map.cols[k]) : "_");
    report->points_in_file = records;
    report->non_finite_dropped = non_finite;
    report->faces_in_file = 0;
  }
  return cloud;
}

void write_text(const fs::path& path, const PointCloud& cloud) {
  if (!cloud.consistent()) fail(path, "cannot write: the cloud's attributes do not match its points");
  const bool nrm = cloud.has_normals(), col = cloud.has_colors(), inten = cloud.has_intensity();
  std::string head = "# x y z";
  if (nrm) head += " nx ny nz";
  if (col) head += " r g b";
  if (inten) head += " i";
  head += "\n";

  AtomicFile out(path);
  out.write(head);
  const std::size_t n = cloud.size();
  const std::size_t nchunks = (n + kWriteChunk - 1) / kWriteChunk;
  constexpr std::size_t kBatch = 64;  // chunks formatted before writing (bounds memory)
  std::vector<std::string> buf(kBatch);
  for (std::size_t b0 = 0; b0 < nchunks; b0 += kBatch) {
    const std::size_t b1 = std::min(nchunks, b0 + kBatch);
    tbb::parallel_for(b0, b1, [&](std::size_t k) {
      std::string& s = buf[k - b0];
      s.clear();
      const std::size_t i1 = std::min(n, (k + 1) * kWriteChunk);
      for (std::size_t i = k * kWriteChunk; i < i1; ++i) {
        const auto& p = cloud.positions[i];
        textnum::append_float(s, p.x());
        s += ' ';
        textnum::append_float(s, p.y());
        s += ' ';
        textnum::append_float(s, p.z());
        if (nrm) {
          for (int d = 0; d < 3; ++d) {
            s += ' ';
            textnum::append_float(s, cloud.normals[i][d]);
          }
        }
        if (col) {
          for (std::uint8_t c : {cloud.colors[i].r, cloud.colors[i].g, cloud.colors[i].b}) {
            s += ' ';
            textnum::append_uint(s, c);
          }
        }
        if (inten) {
          s += ' ';
          textnum::append_float(s, cloud.intensity[i]);
        }
        s += '\n';
      }
    });
    for (std::size_t k = b0; k < b1; ++k) out.write(buf[k - b0]);
  }
  out.commit();
}

}  // namespace cleanpath
