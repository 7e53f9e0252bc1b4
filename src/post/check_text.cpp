// The URScript and CSV checkers (post/check.hpp).
#include <fmt/format.h>

#include <cmath>
#include <map>
#include <set>

#include "post/check_detail.hpp"

namespace cleanpath::check_detail {
namespace {

std::string_view trim(std::string_view s) {
  const std::size_t a = s.find_first_not_of(" \t");
  if (a == std::string_view::npos) return {};
  const std::size_t b = s.find_last_not_of(" \t");
  return s.substr(a, b - a + 1);
}

// Splits at top-level commas (outside (), [] and strings).
std::vector<std::string_view> split_top(std::string_view s) {
  std::vector<std::string_view> out;
  int depth = 0;
  bool str = false;
  std::size_t start = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == '"') str = !str;
    if (str) continue;
    if (c == '(' || c == '[') ++depth;
    if (c == ')' || c == ']') --depth;
    if (c == ',' && depth == 0) {
      out.push_back(trim(s.substr(start, i - start)));
      start = i + 1;
    }
  }
  out.push_back(trim(s.substr(start)));
  return out;
}

bool is_word_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.';
}

const std::set<std::string> kUrBuiltins = {
    "set_tcp", "set_payload", "set_standard_digital_out", "set_digital_out", "set_configurable_digital_out",
    "set_tool_digital_out", "sleep", "popup", "textmsg", "movel", "movej", "movep", "movec", "stopl", "stopj",
    "halt", "sync", "speedl", "speedj", "servoj", "set_tool_voltage", "set_gravity"};

}  // namespace

void check_urscript(const Source& s, const CheckProgramParams&, Problems& out) {
  check_trailing_newline(s, out);
  struct Block {
    std::string kw;
    int line;
    std::size_t indent;
  };
  std::vector<Block> blocks;
  std::set<std::string> defs;
  std::vector<std::pair<std::string, int>> calls;
  for (std::size_t li = 0; li < s.lines.size(); ++li) {
    const int ln = static_cast<int>(li + 1);
    // Strip a comment (outside strings).
    std::string_view l = s.lines[li];
    bool str = false;
    for (std::size_t i = 0; i < l.size(); ++i) {
      if (l[i] == '"') str = !str;
      if (!str && l[i] == '#') {
        l = l.substr(0, i);
        break;
      }
    }
    const std::size_t indent = l.find_first_not_of(" \t");
    l = trim(l);
    if (l.empty()) continue;
    // Words: non-finite numbers and malformed numbers.
    str = false;
    for (std::size_t i = 0; i < l.size();) {
      if (l[i] == '"') {
        const std::size_t j = l.find('"', i + 1);
        i = j == std::string_view::npos ? l.size() : j + 1;
        continue;
      }
      if (!is_word_char(l[i])) {
        ++i;
        continue;
      }
      std::size_t j = i;
      while (j < l.size() && (is_word_char(l[j]) || ((l[j] == '-' || l[j] == '+') && j > i &&
                                                      (l[j - 1] == 'e' || l[j - 1] == 'E') &&
                                                      std::isdigit(static_cast<unsigned char>(l[i])))))
        ++j;
      const std::string_view w = l.substr(i, j - i);
      if (is_nonfinite_word(w)) out.push_back({s.name, ln, fmt::format("non-finite number '{}'", w)});
      else if (std::isdigit(static_cast<unsigned char>(w[0])) || w[0] == '.') {
        double v = 0;
        if (!parse_number(w, v)) out.push_back({s.name, ln, fmt::format("malformed number '{}'", w)});
        else if (!std::isfinite(v)) out.push_back({s.name, ln, fmt::format("number '{}' is not finite", w)});
      }
      i = j;
    }
    const auto starts = [&](std::string_view kw) {
      return l.substr(0, kw.size()) == kw && (l.size() == kw.size() || l[kw.size()] == ' ' || l[kw.size()] == '(' ||
                                              l[kw.size()] == ':');
    };
    if (starts("def") || starts("thread") || starts("if") || starts("while")) {
      const std::string kw(l.substr(0, l.find_first_of(" (:")));
      if (l.back() != ':') out.push_back({s.name, ln, fmt::format("'{}' line must end with ':'", kw)});
      if (kw == "def" || kw == "thread") {
        std::string_view rest = trim(l.substr(kw.size()));
        const std::size_t p = rest.find('(');
        if (p == std::string_view::npos || rest.find(')') == std::string_view::npos)
          out.push_back({s.name, ln, fmt::format("{} needs name():", kw)});
        else
          defs.insert(std::string(trim(rest.substr(0, p))));
      }
      blocks.push_back({kw, ln, indent});
      continue;
    }
    if (starts("elif") || starts("else")) {
      if (blocks.empty() || blocks.back().kw != "if")
        out.push_back({s.name, ln, fmt::format("'{}' without if", l.substr(0, 4))});
      if (l.back() != ':') out.push_back({s.name, ln, "'else'/'elif' line must end with ':'"});
      continue;
    }
    if (l == "end") {
      // Indentation tells which block an 'end' closes: blocks indented deeper than it lack theirs.
      while (blocks.size() > 1 && indent < blocks.back().indent) {
        out.push_back({s.name, blocks.back().line, fmt::format("'{}' has no 'end'", blocks.back().kw)});
        blocks.pop_back();
      }
      if (blocks.empty()) out.push_back({s.name, ln, "'end' without def/if/while/thread"});
      else blocks.pop_back();
      continue;
    }
    if (blocks.empty()) {
      out.push_back({s.name, ln, "statement outside def ... end"});
      continue;
    }
    // Calls at the start of a statement.
    const std::size_t paren = l.find('(');
    const std::string_view callee = paren == std::string_view::npos ? std::string_view{} : trim(l.substr(0, paren));
    bool is_name = !callee.empty();
    for (char c : callee) is_name &= is_word_char(c) && c != '.';
    if (!is_name) continue;
    if (l.back() != ')') {
      if (l.find('=') == std::string_view::npos) out.push_back({s.name, ln, "unbalanced parentheses"});
      continue;
    }
    calls.emplace_back(std::string(callee), ln);
    if (callee != "movel") continue;
    const auto args = split_top(l.substr(paren + 1, l.size() - paren - 2));
    if (args.empty() || args[0].empty()) {
      out.push_back({s.name, ln, "movel needs a pose"});
      continue;
    }
    std::string_view pose = args[0];
    if (pose.substr(0, 11) == "pose_trans(") {
      const auto inner = split_top(pose.substr(11, pose.size() - 12));
      if (pose.back() != ')' || inner.size() != 2) {
        out.push_back({s.name, ln, "movel: pose_trans takes two poses"});
        continue;
      }
      pose = inner[1];
    }
    if (pose.substr(0, 2) == "p[") {
      const auto nums = split_top(pose.substr(2, pose.size() - 3));
      bool ok = pose.back() == ']' && nums.size() == 6;
      for (auto n : nums) {
        double v = 0;
        ok &= parse_number(n, v) || is_nonfinite_word(n);
      }
      if (!ok) out.push_back({s.name, ln, "movel: a pose is p[x, y, z, rx, ry, rz] (6 numbers, m and rad)"});
    }
    std::set<std::string> named;
    for (std::size_t k = 1; k < args.size(); ++k) {
      const std::size_t eq = args[k].find('=');
      if (eq == std::string_view::npos) {
        if (!named.empty()) out.push_back({s.name, ln, "movel: positional argument after a named one"});
        continue;
      }
      const std::string key(trim(args[k].substr(0, eq)));
      if (key != "a" && key != "v" && key != "t" && key != "r") {
        out.push_back({s.name, ln, fmt::format("movel: unknown argument '{}' (a, v, t, r)", key)});
        continue;
      }
      if (!named.insert(key).second) out.push_back({s.name, ln, fmt::format("movel: '{}' given twice", key)});
      double v = 0;
      const std::string_view val = trim(args[k].substr(eq + 1));
      if (parse_number(val, v)) {
        if (!(v >= 0) || (key == "v" && !(v > 0)))
          out.push_back({s.name, ln, fmt::format("movel: {}={} must be {} 0", key, val, key == "v" ? ">" : ">=")});
      }
    }
  }
  for (const Block& b : blocks) out.push_back({s.name, b.line, fmt::format("'{}' has no 'end'", b.kw)});
  for (const auto& [name, ln] : calls)
    if (!defs.count(name) && !kUrBuiltins.count(name))
      out.push_back({s.name, ln, fmt::format("call of undefined function '{}'", name)});
}

void check_csv(const Source& s, const CheckProgramParams& p, Problems& out) {
  check_trailing_newline(s, out);
  // Leading `# ` comment lines (the mark of a program forced past the safety gate) come first.
  std::size_t h = 0;
  while (h < s.lines.size() && !s.lines[h].empty() && s.lines[h][0] == '#') ++h;
  if (h >= s.lines.size() || trim(s.lines[h]).empty()) {
    out.push_back({s.name, static_cast<int>(h + 1), "no header line"});
    return;
  }
  const auto header = split_top(s.lines[h]);
  std::map<std::string, std::size_t> col;
  for (std::size_t i = 0; i < header.size(); ++i) col[std::string(header[i])] = i;
  for (const char* need : {"x", "y", "z", "qw", "qx", "qy", "qz"})
    if (!col.count(need)) out.push_back({s.name, static_cast<int>(h + 1), fmt::format("header has no column '{}'", need)});
  static const std::set<std::string> kText = {"routine", "region", "kind", "name"};
  for (std::size_t li = h + 1; li < s.lines.size(); ++li) {
    const int ln = static_cast<int>(li + 1);
    if (trim(s.lines[li]).empty()) {
      out.push_back({s.name, ln, "empty line"});
      continue;
    }
    const auto f = split_top(s.lines[li]);
    if (f.size() != header.size()) {
      out.push_back({s.name, ln, fmt::format("{} columns, the header has {}", f.size(), header.size())});
      continue;
    }
    std::vector<double> v(f.size(), 0.0);
    std::vector<bool> ok(f.size(), false);
    for (std::size_t i = 0; i < f.size(); ++i) {
      if (kText.count(std::string(header[i]))) continue;
      if (!parse_number(f[i], v[i]) || !std::isfinite(v[i])) {
        out.push_back({s.name, ln, fmt::format("column '{}': '{}' is not a finite number", header[i], f[i])});
        continue;
      }
      ok[i] = true;
    }
    if (col.count("qw") && col.count("qx") && col.count("qy") && col.count("qz")) {
      const std::size_t a = col["qw"], b = col["qx"], c = col["qy"], d = col["qz"];
      if (ok[a] && ok[b] && ok[c] && ok[d]) {
        const double n = std::sqrt(v[a] * v[a] + v[b] * v[b] + v[c] * v[c] + v[d] * v[d]);
        if (!(std::abs(n - 1) <= p.quaternion_tolerance))
          out.push_back({s.name, ln, fmt::format("quaternion norm {:.9f} is not 1 within {:g}", n, p.quaternion_tolerance)});
      }
    }
    for (const char* flag : {"laser", "fine"})
      if (col.count(flag) && ok[col[flag]] && v[col[flag]] != 0 && v[col[flag]] != 1)
        out.push_back({s.name, ln, fmt::format("column '{}' must be 0 or 1", flag)});
    if (col.count("speed") && ok[col["speed"]] && !(v[col["speed"]] > 0))
      out.push_back({s.name, ln, "column 'speed' must be > 0"});
  }
}

}  // namespace cleanpath::check_detail
