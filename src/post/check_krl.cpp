// The KRL checker (post/check.hpp): one statement a line; DEF/END, DEFFCT/ENDFCT, DEFDAT/ENDDAT
// and control blocks; DECL before statements; LIN/PTP targets and called DEFs declared; TRIGGER
// followed by a motion; no bare $OUT after an approximated motion.
#include <fmt/format.h>

#include <cmath>
#include <map>
#include <set>

#include "post/check_detail.hpp"

namespace cleanpath::check_detail {
namespace {

struct Tok {
  enum Kind { ident, number, string, punct } kind;
  std::string text;
};

bool alpha(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_'; }
bool digit(char c) { return c >= '0' && c <= '9'; }

std::vector<Tok> tokens(std::string_view l, bool& unclosed) {
  std::vector<Tok> t;
  unclosed = false;
  std::size_t i = 0;
  while (i < l.size()) {
    const char c = l[i];
    if (c == ' ' || c == '\t') {
      ++i;
    } else if (c == ';') {
      break;
    } else if (c == '"' || c == '\'') {
      const std::size_t j = l.find(c, i + 1);
      if (j == std::string_view::npos) {
        unclosed = true;
        break;
      }
      t.push_back({Tok::string, std::string(l.substr(i + 1, j - i - 1))});
      i = j + 1;
    } else if (alpha(c) || c == '$' || c == '#') {
      std::size_t j = i + 1;
      while (j < l.size() && (alpha(l[j]) || digit(l[j]) || l[j] == '$')) ++j;
      t.push_back({Tok::ident, std::string(l.substr(i, j - i))});
      i = j;
    } else if (number_starts(l, i)) {
      const std::size_t j = number_end(l, i);
      t.push_back({Tok::number, std::string(l.substr(i, j - i))});
      i = j;
    } else if (i + 1 < l.size() && (l.substr(i, 2) == "==" || l.substr(i, 2) == "<>" || l.substr(i, 2) == "<=" ||
                                     l.substr(i, 2) == ">=")) {
      t.push_back({Tok::punct, std::string(l.substr(i, 2))});
      i += 2;
    } else {
      t.push_back({Tok::punct, std::string(1, c)});
      ++i;
    }
  }
  return t;
}

const std::set<std::string> kTypes = {"int", "real", "bool", "char", "frame", "pos", "e6pos", "axis", "e6axis",
                                      "signal", "load", "struc", "enum"};
const std::set<std::string> kMotions = {"lin", "ptp", "circ", "slin", "sptp", "scirc", "lin_rel", "ptp_rel"};
const std::set<std::string> kApprox = {"c_dis", "c_ptp", "c_vel", "c_ori", "c_spl"};
const std::set<std::string> kBuiltins = {"bas", "msgnotify", "msgquit", "msgdialog", "halt", "brake", "wait",
                                         "continue", "exit", "return", "goto", "interrupt", "pulse"};
const std::set<std::string> kSystemData = {"xhome", "base_data", "tool_data", "load_data", "machine_def", "machine_tool_dat",
                                           "machine_frame_dat", "true", "false"};

struct Line {
  std::vector<Tok> t;
  int line = 0;
};

struct FileInfo {
  const Source* src = nullptr;
  bool is_dat = false;
  std::vector<Line> lines;
};

class KrlChecker {
 public:
  // The params are RAPID's (module size, quaternion norm): KRL has neither, so none apply here.
  KrlChecker(const std::vector<const Source*>& files, const CheckProgramParams& /*params*/, Problems& out)
      : out_(out) {
    for (const Source* s : files) {
      FileInfo f;
      f.src = s;
      f.is_dat = lower(std::filesystem::path(s->name).extension().string()) == ".dat";
      for (std::size_t i = 0; i < s->lines.size(); ++i) {
        std::string_view l = s->lines[i];
        const std::size_t k = l.find_first_not_of(" \t");
        if (k == std::string_view::npos || l[k] == '&') continue;  // blank, or &ACCESS/&REL attributes
        bool unclosed = false;
        Line ln{tokens(l, unclosed), static_cast<int>(i + 1)};
        if (unclosed) problem(*s, ln.line, "string not closed on its line");
        if (!ln.t.empty()) f.lines.push_back(std::move(ln));
      }
      files_.push_back(std::move(f));
    }
  }

  void run() {
    for (const FileInfo& f : files_) collect(f);
    for (const FileInfo& f : files_) check(f);
  }

 private:
  void problem(const Source& s, int line, const std::string& m) { out_.push_back({s.name, line, m}); }

  static std::string head(const Line& l, std::size_t i = 0) {
    return i < l.t.size() && l.t[i].kind == Tok::ident ? lower(l.t[i].text) : "";
  }

  // A declaration: [GLOBAL] DECL [GLOBAL] [CONST] type name[...] [= value], or `type name` for a
  // predefined type. Returns the declared names.
  static std::vector<std::string> decl_names(const Line& l, bool* global = nullptr) {
    std::size_t i = 0;
    bool g = false;
    if (head(l, i) == "global") g = true, ++i;
    const bool decl = head(l, i) == "decl";
    if (decl) ++i;
    if (head(l, i) == "global") g = true, ++i;
    if (head(l, i) == "const") ++i;
    if (!decl && !kTypes.count(head(l, i))) return {};
    if (i >= l.t.size() || l.t[i].kind != Tok::ident) return {};
    ++i;  // the type
    std::vector<std::string> names;
    int depth = 0;
    bool expect = true;
    for (; i < l.t.size(); ++i) {
      const Tok& t = l.t[i];
      if (t.text == "{" || t.text == "[" || t.text == "(") ++depth;
      if (t.text == "}" || t.text == "]" || t.text == ")") --depth;
      if (depth == 0 && t.text == "=") expect = false;
      if (depth == 0 && t.text == ",") expect = true;
      else if (expect && depth == 0 && t.kind == Tok::ident) {
        names.push_back(lower(t.text));
        expect = false;
      }
    }
    if (global) *global = g;
    return names;
  }

  void collect(const FileInfo& f) {
    int depth = 0;
    for (const Line& l : f.lines) {
      const std::string h = head(l) == "global" ? head(l, 1) : head(l);
      const std::size_t off = head(l) == "global" ? 1 : 0;
      if (h == "def" || h == "deffct") {
        const std::size_t ni = off + (h == "def" ? 1 : 2);
        if (ni < l.t.size()) defs_.insert(lower(l.t[ni].text));
        ++depth;
        continue;
      }
      if (h == "end" || h == "endfct") {
        depth = std::max(0, depth - 1);
        continue;
      }
      if (f.is_dat) {
        bool g = false;
        for (const std::string& n : decl_names(l, &g)) {
          dat_[f.src->stem + "/" + n] = true;
          if (g) global_.insert(n);
        }
      }
    }
  }

  bool declared(const FileInfo& f, const std::string& name, const std::set<std::string>& locals) const {
    const std::string n = lower(name);
    return locals.count(n) || dat_.count(lower(f.src->stem) + "/" + n) || dat_.count(f.src->stem + "/" + n) ||
           global_.count(n) || kSystemData.count(n) || n[0] == '$' || n[0] == '#';
  }

  void generic(const Source& s, const Line& l) {
    for (const Tok& t : l.t) {
      if (t.kind == Tok::number) {
        double v = 0;
        if (!parse_number(t.text, v)) problem(s, l.line, fmt::format("malformed number '{}'", t.text));
        else if (!std::isfinite(v)) problem(s, l.line, fmt::format("number '{}' is not finite", t.text));
      } else if (t.kind == Tok::ident) {
        if (is_nonfinite_word(t.text)) problem(s, l.line, fmt::format("non-finite number '{}'", t.text));
        else if (t.text[0] != '$' && t.text[0] != '#' && t.text.size() > 24)
          problem(s, l.line, fmt::format("name '{}' has {} characters (KRL allows 24)", t.text, t.text.size()));
      }
    }
  }

  void check(const FileInfo& f) {
    const Source& s = *f.src;
    check_trailing_newline(s, out_);
    std::vector<std::pair<std::string, int>> blocks;  // DEF/DEFFCT/DEFDAT and control blocks
    std::set<std::string> locals;
    bool statements = false, first_def = true, seen_unit = false;
    int last_motion = 0, trigger = 0;
    bool last_approx = false;
    const auto in_unit = [&] {
      for (const auto& b : blocks)
        if (b.first == "DEF" || b.first == "DEFFCT") return true;
      return false;
    };
    for (const Line& l : f.lines) {
      generic(s, l);
      const std::string h0 = head(l);
      const std::size_t off = h0 == "global" ? 1 : 0;
      const std::string h = head(l, off);
      if (h == "def" || h == "deffct" || h == "defdat") {
        if (in_unit() || (!blocks.empty() && blocks.back().first == "DEFDAT"))
          problem(s, blocks.back().second, fmt::format("{} has no {}", blocks.back().first,
                                                       blocks.back().first == "DEFDAT" ? "ENDDAT" : "END"));
        blocks.clear();
        const std::string kind = h == "def" ? "DEF" : h == "deffct" ? "DEFFCT" : "DEFDAT";
        if ((kind == "DEFDAT") != f.is_dat)
          problem(s, l.line, fmt::format("{} in a .{} file", kind, f.is_dat ? "dat" : "src"));
        const std::size_t ni = off + (h == "deffct" ? 2 : 1);
        const std::string name = ni < l.t.size() ? l.t[ni].text : "";
        if (first_def && kind != "DEFFCT" && lower(name) != lower(s.stem))
          problem(s, l.line, fmt::format("{} {} must be named after the file ({})", kind, name, s.stem));
        first_def = false;
        seen_unit = true;
        blocks.emplace_back(kind, l.line);
        locals.clear();
        statements = false;
        last_motion = 0;
        last_approx = false;
        trigger = 0;
        continue;
      }
      if (h == "end" || h == "endfct" || h == "enddat") {
        const std::string want = h == "end" ? "DEF" : h == "endfct" ? "DEFFCT" : "DEFDAT";
        while (!blocks.empty() && blocks.back().first != want) {
          problem(s, blocks.back().second, fmt::format("{} has no END{}", blocks.back().first, blocks.back().first));
          blocks.pop_back();
        }
        if (blocks.empty()) problem(s, l.line, fmt::format("{} without {}", l.t[0].text, want));
        else blocks.pop_back();
        if (trigger) problem(s, trigger, "TRIGGER not followed by a motion");
        trigger = 0;
        continue;
      }
      if (blocks.empty()) {
        problem(s, l.line, seen_unit ? "text after END" : "text before DEF/DEFDAT");
        continue;
      }
      const auto names = decl_names(l);
      if (!names.empty()) {
        if (statements) problem(s, l.line, "DECL after the first statement (declare before use)");
        for (const auto& n : names) locals.insert(n);
        continue;
      }
      if (f.is_dat) {
        problem(s, l.line, "only declarations belong in a .dat file");
        continue;
      }
      statements = true;
      // control blocks
      static const std::map<std::string, std::string> opens = {
          {"if", "IF"}, {"for", "FOR"}, {"while", "WHILE"}, {"loop", "LOOP"}, {"repeat", "REPEAT"}, {"switch", "SWITCH"}};
      static const std::map<std::string, std::string> closes = {{"endif", "IF"},     {"endfor", "FOR"},
                                                                {"endwhile", "WHILE"}, {"endloop", "LOOP"},
                                                                {"until", "REPEAT"}, {"endswitch", "SWITCH"}};
      if (const auto o = opens.find(h); o != opens.end()) {
        blocks.emplace_back(o->second, l.line);
        last_motion = 0;
        continue;
      }
      if (const auto c = closes.find(h); c != closes.end()) {
        if (blocks.empty() || blocks.back().first != c->second) problem(s, l.line, fmt::format("{} without {}", l.t[0].text, c->second));
        else blocks.pop_back();
        last_motion = 0;
        continue;
      }
      if (h == "else" || h == "case" || h == "default") continue;
      if (kMotions.count(h)) {
        if (l.t.size() < 2) {
          problem(s, l.line, fmt::format("{} without a target", l.t[0].text));
          continue;
        }
        if (l.t[1].kind == Tok::ident && !declared(f, l.t[1].text, locals))
          problem(s, l.line, fmt::format("{} target '{}' is not declared", l.t[0].text, l.t[1].text));
        last_approx = false;
        for (const Tok& t : l.t)
          if (t.kind == Tok::ident && kApprox.count(lower(t.text))) last_approx = true;
        last_motion = l.line;
        trigger = 0;
        continue;
      }
      if (h == "trigger") {
        // TRIGGER WHEN DISTANCE=0|1 DELAY=ms DO statement
        if (head(l, 1) != "when" || head(l, 2) != "distance" || l.t.size() < 5 || l.t[3].text != "=") {
          if (head(l, 2) != "path") problem(s, l.line, "TRIGGER must read TRIGGER WHEN DISTANCE=0|1 DELAY=ms DO ...");
        } else if (l.t[4].text != "0" && l.t[4].text != "1") {
          problem(s, l.line, fmt::format("TRIGGER DISTANCE must be 0 (start) or 1 (end), not {}", l.t[4].text));
        }
        bool has_do = false;
        for (const Tok& t : l.t) has_do |= t.kind == Tok::ident && lower(t.text) == "do";
        if (!has_do) problem(s, l.line, "TRIGGER without DO");
        if (!trigger) trigger = l.line;
        continue;
      }
      if (h == "wait") {
        last_approx = false;  // WAIT SEC / WAIT FOR stop the advance run
        continue;
      }
      if (h == "$out" && l.t.size() > 1 && l.t[1].text == "[") {
        if (last_motion && last_approx)
          problem(s, l.line, fmt::format("bare {} after the approximated motion at line {}: it runs in the advance "
                                         "run, ahead of the robot (use TRIGGER WHEN DISTANCE)", l.t[0].text, last_motion));
        continue;
      }
      // A call: name( ... )
      if (l.t.size() >= 2 && l.t[0].kind == Tok::ident && l.t[1].text == "(" && h[0] != '$') {
        if (!defs_.count(h) && !kBuiltins.count(h))
          problem(s, l.line, fmt::format("call of undeclared subprogram '{}'", l.t[0].text));
        continue;
      }
      // An assignment: name[...] = expr
      if (l.t[0].kind == Tok::ident) {
        bool assign = false;
        for (const Tok& t : l.t) assign |= t.text == "=";
        if (assign && !declared(f, l.t[0].text, locals) && !kBuiltins.count(h))
          problem(s, l.line, fmt::format("assignment to undeclared '{}'", l.t[0].text));
        if (h == "$vel" && l.t.size() >= 5 && lower(l.t[2].text) == "cp" && l.t[3].text == "=") {
          double v = 0;
          if (parse_number(l.t[4].text, v) && !(v > 0 && v <= 3))
            problem(s, l.line, fmt::format("$VEL.CP {} m/s is not in (0, 3]", l.t[4].text));
        }
      }
    }
    for (const auto& b : blocks)
      problem(s, b.second, fmt::format("{} has no {}", b.first,
                                       b.first == "DEF" ? "END" : b.first == "DEFDAT" ? "ENDDAT" : b.first == "DEFFCT" ? "ENDFCT" : "END" + b.first));
    if (!seen_unit) problem(s, 1, f.is_dat ? "no DEFDAT" : "no DEF");
  }

  Problems& out_;
  std::vector<FileInfo> files_;
  std::set<std::string> defs_, global_;
  std::map<std::string, bool> dat_;
};

}  // namespace

void check_krl(const std::vector<const Source*>& files, const CheckProgramParams& p, Problems& out) {
  KrlChecker(files, p, out).run();
}

}  // namespace cleanpath::check_detail
