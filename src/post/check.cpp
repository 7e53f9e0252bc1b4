// check_program: dispatch by extension, shared helpers (post/check.hpp).
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "post/check_detail.hpp"

namespace cleanpath {
namespace check_detail {

Source make_source(const PostFile& f) {
  Source s;
  s.name = f.name;
  s.stem = std::filesystem::path(f.name).stem().string();
  s.text = f.content;
  return s;
}

void index_lines(Source& s) {
  s.lines.clear();
  std::string_view all = s.text;
  std::size_t start = 0;
  while (start < all.size()) {
    std::size_t nl = all.find('\n', start);
    if (nl == std::string_view::npos) nl = all.size();
    std::string_view line = all.substr(start, nl - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    s.lines.push_back(line);
    start = nl + 1;
  }
}

void check_trailing_newline(const Source& s, Problems& out) {
  if (s.text.empty() || s.text.back() != '\n')
    out.push_back({s.name, static_cast<int>(std::max<std::size_t>(s.lines.size(), 1)),
                   "no newline at the end of the file"});
}

std::string lower(std::string_view s) {
  std::string o(s);
  for (char& c : o) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

namespace {
bool digit_at(std::string_view l, std::size_t i) { return i < l.size() && l[i] >= '0' && l[i] <= '9'; }
}  // namespace

bool number_starts(std::string_view l, std::size_t i) {
  return digit_at(l, i) || (i < l.size() && l[i] == '.' && digit_at(l, i + 1));
}

std::size_t number_end(std::string_view l, std::size_t i) {
  std::size_t j = i;
  while (digit_at(l, j) || (j < l.size() && l[j] == '.')) ++j;
  if (j < l.size() && (l[j] == 'e' || l[j] == 'E')) {
    std::size_t k = j + 1;
    if (k < l.size() && (l[k] == '+' || l[k] == '-')) ++k;
    if (digit_at(l, k)) {
      j = k;
      while (digit_at(l, j)) ++j;
    }
  }
  return j;
}

bool parse_number(std::string_view s, double& v) {
  if (s.empty()) return false;
  const std::string t(s);
  char* end = nullptr;
  errno = 0;
  v = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size()) return false;
  if (errno == ERANGE && std::isinf(v)) v = HUGE_VAL;  // overflow: reported as non-finite
  return true;
}

bool is_nonfinite_word(std::string_view s) {
  std::string l = lower(s);
  if (!l.empty() && (l[0] == '-' || l[0] == '+')) l.erase(0, 1);
  return l == "nan" || l == "inf" || l == "infinity" || l == "1.#inf" || l == "-nan";
}

}  // namespace check_detail

std::string format_problem(const ProgramProblem& p) {
  return fmt::format("{}:{}: {}", p.file, p.line, p.message);
}

std::string program_dialect(const std::filesystem::path& file) {
  const std::string ext = check_detail::lower(file.extension().string());
  if (ext == ".mod" || ext == ".modx" || ext == ".sys") return "rapid";
  if (ext == ".cfg") return "cfg";
  if (ext == ".src" || ext == ".dat") return "krl";
  if (ext == ".script") return "urscript";
  if (ext == ".csv") return "csv";
  fail(file, "unknown program dialect: the extension must be .mod/.modx/.sys (RAPID), .cfg (a RAPID SYS.cfg fragment), "
             ".src/.dat (KRL), .script (URScript) or .csv");
}

std::vector<ProgramProblem> check_program(const std::vector<PostFile>& files, const CheckProgramParams& params) {
  using namespace check_detail;
  std::vector<Source> sources;
  std::vector<std::string> dialects;
  sources.reserve(files.size());
  for (const PostFile& f : files) {
    dialects.push_back(program_dialect(f.name));
    sources.push_back(make_source(f));
  }
  for (Source& s : sources) index_lines(s);  // views into the text where it finally lives
  Problems out;
  std::vector<const Source*> rapid, krl, cfg;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    if (dialects[i] == "rapid") rapid.push_back(&sources[i]);
    if (dialects[i] == "krl") krl.push_back(&sources[i]);
    if (dialects[i] == "cfg") cfg.push_back(&sources[i]);
    if (dialects[i] == "urscript") check_urscript(sources[i], params, out);
    if (dialects[i] == "csv") check_csv(sources[i], params, out);
  }
  if (!rapid.empty()) check_rapid(rapid, params, out);
  if (!krl.empty()) check_krl(krl, params, out);
  for (const Source* c : cfg) check_cfg(*c, rapid, out);
  // File order as given, then line order (stable: same-line problems keep their order).
  std::map<std::string, std::size_t> order;
  for (std::size_t i = 0; i < files.size(); ++i) order.emplace(files[i].name, i);
  std::stable_sort(out.begin(), out.end(), [&](const ProgramProblem& a, const ProgramProblem& b) {
    const std::size_t oa = order[a.file], ob = order[b.file];
    return oa != ob ? oa < ob : a.line < b.line;
  });
  return out;
}

std::vector<ProgramProblem> check_program_files(const std::vector<std::filesystem::path>& files,
                                                const CheckProgramParams& params) {
  std::vector<PostFile> loaded;
  for (const auto& f : files) {
    program_dialect(f);  // unknown extension: an Error before reading anything
    std::error_code ec;
    if (!std::filesystem::is_regular_file(f, ec)) fail(f, "cannot read the file (missing or not a regular file)");
    std::string content;
    if (std::filesystem::file_size(f, ec) > 0) {
      const MappedFile m(f);
      content.assign(m.view());
    }
    loaded.push_back({f.string(), std::move(content)});
  }
  return check_program(loaded, params);
}

}  // namespace cleanpath
