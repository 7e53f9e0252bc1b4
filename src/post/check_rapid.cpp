// The RAPID checker (post/check.hpp). A small tokenizer and statement splitter for the RAPID we
// and people write (not the whole language: no expressions are evaluated), then structure,
// declarations and the motion / IO instructions our programs use.
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <set>

#include "post/check_detail.hpp"

namespace cleanpath::check_detail {
namespace {

struct Tok {
  enum Kind { ident, number, string, punct } kind;
  std::string text;
  int line;
};

struct Statement {
  std::vector<Tok> t;
  int line = 0;
  bool structural = false;
};

bool is_alpha(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

const std::set<std::string> kStructural = {
    "module", "endmodule", "proc", "endproc", "func", "endfunc", "trap", "endtrap", "if", "elseif",
    "else", "endif", "for", "endfor", "while", "endwhile", "test", "case", "default", "endtest",
    "error", "undo", "backward"};

struct Symbol {
  std::string type;     // lower case
  std::string storage;  // const | var | pers
  std::string file;
  int line = 0;
  bool fine_zone = false;  // zonedata with finep TRUE
  int eax = -1;            // robtarget / jointtarget: 1 eax_a set, 0 eax_a 9E9, -1 unknown
  std::string ufmec;       // wobjdata: the unit moving it ("" none)
};

std::string lower_text(const Tok& t) { return lower(t.text); }

// ---- tokenizer and statements ---------------------------------------------------------------
std::vector<Statement> statements(const Source& s, const CheckProgramParams&, Problems& out) {
  std::vector<std::vector<Tok>> lines(s.lines.size());
  std::size_t first = 0;
  // A .modx/.mod may start with a %%% VERSION/LANGUAGE %%% header.
  if (!s.lines.empty() && s.lines[0].find("%%%") != std::string_view::npos) {
    for (std::size_t i = 1; i < s.lines.size(); ++i)
      if (s.lines[i].find("%%%") != std::string_view::npos) {
        first = i + 1;
        break;
      }
  }
  for (std::size_t li = first; li < s.lines.size(); ++li) {
    const std::string_view l = s.lines[li];
    const int ln = static_cast<int>(li + 1);
    std::size_t i = 0;
    while (i < l.size()) {
      const char c = l[i];
      if (c == ' ' || c == '\t') {
        ++i;
      } else if (c == '!') {
        break;
      } else if (c == '"') {
        std::size_t j = i + 1;
        std::string text;
        bool closed = false;
        while (j < l.size()) {
          if (l[j] == '"' && j + 1 < l.size() && l[j + 1] == '"') {
            text += '"';
            j += 2;
          } else if (l[j] == '\\' && j + 1 < l.size() && l[j + 1] == '\\') {
            text += '\\';
            j += 2;
          } else if (l[j] == '"') {
            closed = true;
            ++j;
            break;
          } else {
            text += l[j++];
          }
        }
        if (!closed) out.push_back({s.name, ln, "string not closed on its line"});
        if (text.size() > 80)
          out.push_back({s.name, ln, fmt::format("string of {} characters (RAPID strings hold at most 80)", text.size())});
        lines[li].push_back({Tok::string, text, ln});
        i = j;
      } else if (is_alpha(c) || c == '_') {
        std::size_t j = i;
        while (j < l.size() && (is_alpha(l[j]) || is_digit(l[j]) || l[j] == '_')) ++j;
        lines[li].push_back({Tok::ident, std::string(l.substr(i, j - i)), ln});
        i = j;
      } else if (number_starts(l, i)) {
        const std::size_t j = number_end(l, i);
        lines[li].push_back({Tok::number, std::string(l.substr(i, j - i)), ln});
        i = j;
      } else if (c == ':' && i + 1 < l.size() && l[i + 1] == '=') {
        lines[li].push_back({Tok::punct, ":=", ln});
        i += 2;
      } else if ((c == '<' || c == '>') && i + 1 < l.size() && (l[i + 1] == '=' || l[i + 1] == '>')) {
        lines[li].push_back({Tok::punct, std::string(l.substr(i, 2)), ln});
        i += 2;
      } else {
        if (std::string_view("[](){},;:\\+-*/<>=%.").find(c) == std::string_view::npos)
          out.push_back({s.name, ln, fmt::format("unexpected character '{}'", c)});
        lines[li].push_back({Tok::punct, std::string(1, c), ln});
        ++i;
      }
    }
  }
  std::vector<Statement> st;
  Statement cur;
  const auto flush_missing = [&] {
    if (!cur.t.empty()) out.push_back({s.name, cur.line, "statement not ended by ';'"});
    cur = {};
  };
  for (auto& toks : lines) {
    if (toks.empty()) continue;
    const std::string head = toks[0].kind == Tok::ident ? lower_text(toks[0]) : "";
    bool structural = kStructural.count(head) > 0;
    if (head == "if") {  // a compact IF (no THEN on the line) is an ordinary statement
      structural = false;
      for (const Tok& t : toks)
        if (t.kind == Tok::ident && lower_text(t) == "then") structural = true;
    }
    if (structural && cur.t.empty()) {
      st.push_back({toks, toks[0].line, true});
      continue;
    }
    if (structural) {
      flush_missing();
      st.push_back({toks, toks[0].line, true});
      continue;
    }
    for (Tok& t : toks) {
      if (cur.t.empty()) cur.line = t.line;
      if (t.kind == Tok::punct && t.text == ";") {
        st.push_back(std::move(cur));
        cur = {};
        continue;
      }
      cur.t.push_back(std::move(t));
    }
    // A statement may continue on the next line only inside brackets or after an operator or a
    // comma; otherwise its ';' is missing (and the next line would be glued onto it).
    if (!cur.t.empty()) {
      int depth = 0;
      for (const Tok& t : cur.t)
        if (t.kind == Tok::punct) {
          if (t.text == "[" || t.text == "(" || t.text == "{") ++depth;
          if (t.text == "]" || t.text == ")" || t.text == "}") --depth;
        }
      const Tok& last = cur.t.back();
      static const std::set<std::string> joins = {",", ":=", "+", "-", "*", "/", "\\", "=", "<", ">", "<=", ">=", "<>"};
      const bool continues = depth > 0 || (last.kind == Tok::punct && joins.count(last.text)) ||
                             (last.kind == Tok::ident && (lower_text(last) == "and" || lower_text(last) == "or"));
      if (!continues) {
        out.push_back({s.name, last.line, "statement not ended by ';'"});
        cur = {};
      }
    }
  }
  flush_missing();
  return st;
}

// ---- aggregates -----------------------------------------------------------------------------
struct Node {
  bool list = false;
  std::vector<Node> items;
  std::vector<Tok> atom;  // tokens of a scalar item
};

// Parses [ ... ] starting at t[i]; returns false on a syntax error.
bool parse_aggregate(const std::vector<Tok>& t, std::size_t& i, Node& n) {
  if (i >= t.size() || t[i].text != "[") return false;
  ++i;
  n.list = true;
  while (i < t.size()) {
    if (t[i].text == "]" && n.items.empty()) {
      ++i;
      return true;
    }
    Node item;
    if (t[i].text == "[") {
      if (!parse_aggregate(t, i, item)) return false;
    } else {
      int depth = 0;
      while (i < t.size()) {
        const std::string& x = t[i].text;
        if (t[i].kind == Tok::punct && depth == 0 && (x == "," || x == "]")) break;
        if (t[i].kind == Tok::punct && (x == "(" || x == "[" || x == "{")) ++depth;
        if (t[i].kind == Tok::punct && (x == ")" || x == "]" || x == "}")) --depth;
        item.atom.push_back(t[i++]);
      }
      if (item.atom.empty()) return false;
    }
    n.items.push_back(std::move(item));
    if (i >= t.size()) return false;
    if (t[i].text == ",") {
      ++i;
      continue;
    }
    if (t[i].text == "]") {
      ++i;
      return true;
    }
    return false;
  }
  return false;
}

std::optional<double> atom_number(const Node& n) {
  if (n.list || n.atom.empty()) return std::nullopt;
  std::size_t i = 0;
  double sign = 1;
  if (n.atom[0].text == "-" || n.atom[0].text == "+") {
    sign = n.atom[0].text == "-" ? -1 : 1;
    i = 1;
  }
  if (i + 1 != n.atom.size() || n.atom[i].kind != Tok::number) return std::nullopt;
  double v = 0;
  if (!parse_number(n.atom[i].text, v)) return std::nullopt;
  return sign * v;
}
bool atom_bool(const Node& n) {
  return !n.list && n.atom.size() == 1 && n.atom[0].kind == Tok::ident &&
         (lower_text(n.atom[0]) == "true" || lower_text(n.atom[0]) == "false");
}

class AggregateCheck {
 public:
  AggregateCheck(const Source& s, int line, std::string what, const CheckProgramParams& p, Problems& out)
      : s_(s), line_(line), what_(std::move(what)), p_(p), out_(out) {}

  void problem(const std::string& m) { out_.push_back({s_.name, line_, fmt::format("{}: {}", what_, m)}); }

  // n numbers; values returned when all are numbers (identifiers are accepted as named constants).
  std::optional<std::vector<double>> nums(const Node& n, std::size_t count, const char* field) {
    if (!n.list || n.items.size() != count) {
      problem(fmt::format("{} must be a list of {} numbers", field, count));
      return std::nullopt;
    }
    std::vector<double> v;
    bool all = true;
    for (const Node& it : n.items) {
      const auto x = atom_number(it);
      if (x) {
        v.push_back(*x);
      } else {
        all = false;
        if (it.list) problem(fmt::format("{} must hold numbers, not a list", field));
      }
    }
    if (!all) return std::nullopt;
    return v;
  }
  void quat(const Node& n, const char* field) {
    const auto q = nums(n, 4, field);
    if (!q) return;
    const double norm = std::sqrt((*q)[0] * (*q)[0] + (*q)[1] * (*q)[1] + (*q)[2] * (*q)[2] + (*q)[3] * (*q)[3]);
    if (!(std::abs(norm - 1) <= p_.quaternion_tolerance))
      problem(fmt::format("{} quaternion norm {:.9f} is not 1 within {:g}", field, norm, p_.quaternion_tolerance));
  }
  void pose(const Node& n, const char* field) {
    if (!n.list || n.items.size() != 2) return problem(fmt::format("{} must be [[x,y,z],[q1,q2,q3,q4]]", field));
    nums(n.items[0], 3, field);
    quat(n.items[1], field);
  }
  void boolean(const Node& n, const char* field) {
    if (!atom_bool(n)) problem(fmt::format("{} must be TRUE or FALSE", field));
  }
  void load(const Node& n) {
    if (!n.list || n.items.size() != 6) return problem("tload must be [mass,[cog],[aom],ix,iy,iz]");
    const auto m = atom_number(n.items[0]);
    if (m && !(*m > 0)) problem("tload mass must be > 0");
    nums(n.items[1], 3, "tload cog");
    quat(n.items[2], "tload aom");
  }

  void check(const std::string& type, const Node& n, bool* fine_zone) {
    if (type == "robtarget") {
      if (!n.list || n.items.size() != 4)
        return problem("robtarget must be [[x,y,z],[q1,q2,q3,q4],[cf1,cf4,cf6,cfx],[eax_a,..,eax_f]]");
      nums(n.items[0], 3, "trans");
      quat(n.items[1], "rot");
      if (const auto c = nums(n.items[2], 4, "robconf"))
        for (double x : *c)
          if (x != std::floor(x)) problem("robconf values must be integers");
      nums(n.items[3], 6, "extax");
    } else if (type == "jointtarget") {
      if (!n.list || n.items.size() != 2) return problem("jointtarget must be [[rax_1,..,rax_6],[eax_a,..,eax_f]]");
      nums(n.items[0], 6, "robax");
      nums(n.items[1], 6, "extax");
    } else if (type == "tooldata") {
      if (!n.list || n.items.size() != 3) return problem("tooldata must be [robhold,tframe,tload]");
      boolean(n.items[0], "robhold");
      pose(n.items[1], "tframe");
      load(n.items[2]);
    } else if (type == "wobjdata") {
      if (!n.list || n.items.size() != 5) return problem("wobjdata must be [robhold,ufprog,ufmec,uframe,oframe]");
      boolean(n.items[0], "robhold");
      boolean(n.items[1], "ufprog");
      if (n.items[2].list || n.items[2].atom.size() != 1 || n.items[2].atom[0].kind != Tok::string)
        problem("ufmec must be a string");
      else if (!n.items[2].atom[0].text.empty() && atom_bool(n.items[1]) && lower_text(n.items[1].atom[0]) == "true")
        problem("ufmec names a unit but ufprog is TRUE: a work object moved by a unit needs ufprog FALSE");
      pose(n.items[3], "uframe");
      pose(n.items[4], "oframe");
    } else if (type == "speeddata") {
      if (const auto v = nums(n, 4, "speeddata"))
        for (double x : *v)
          if (!(x > 0)) problem("speeddata values must be > 0");
    } else if (type == "zonedata") {
      if (!n.list || n.items.size() != 7) return problem("zonedata must be [finep,pzone_tcp,pzone_ori,pzone_eax,zone_ori,zone_leax,zone_reax]");
      boolean(n.items[0], "finep");
      if (fine_zone && atom_bool(n.items[0])) *fine_zone = lower_text(n.items[0].atom[0]) == "true";
      for (std::size_t i = 1; i < 7; ++i) {
        const auto x = atom_number(n.items[i]);
        if (x && *x < 0) problem("zonedata distances must be >= 0");
      }
    } else if (type == "pose") {
      pose(n, "pose");
    } else if (type == "orient") {
      quat(n, "orient");
    } else if (type == "loaddata") {
      load(n);
    }
    (void)s_;
  }

 private:
  const Source& s_;
  int line_;
  std::string what_;
  const CheckProgramParams& p_;
  Problems& out_;
};

// ---- declarations ---------------------------------------------------------------------------
struct Decl {
  std::string storage, type, name;
  std::size_t value = 0;  // index of the first value token (after :=), 0 = none
};
std::optional<Decl> parse_decl(const Statement& st) {
  std::size_t i = 0;
  const auto& t = st.t;
  if (i < t.size() && t[i].kind == Tok::ident && (lower_text(t[i]) == "local" || lower_text(t[i]) == "task")) ++i;
  if (i >= t.size() || t[i].kind != Tok::ident) return std::nullopt;
  const std::string storage = lower_text(t[i]);
  if (storage != "const" && storage != "var" && storage != "pers") return std::nullopt;
  Decl d;
  d.storage = storage;
  if (i + 2 >= t.size() || t[i + 1].kind != Tok::ident || t[i + 2].kind != Tok::ident) {
    d.type = "?";
    return d;
  }
  d.type = lower_text(t[i + 1]);
  d.name = t[i + 2].text;
  for (std::size_t j = i + 3; j < t.size(); ++j)
    if (t[j].text == ":=") {
      d.value = j + 1;
      break;
    }
  return d;
}

// ---- predefined data ------------------------------------------------------------------------
const std::map<std::string, std::string>& predefined() {
  static const std::map<std::string, std::string> m = [] {
    std::map<std::string, std::string> p;
    for (int v : {5, 10, 20, 30, 40, 50, 60, 80, 100, 150, 200, 300, 400, 500, 600, 800, 1000, 1500, 2000, 2500,
                  3000, 4000, 5000, 6000, 7000})
      p[fmt::format("v{}", v)] = "speeddata";
    p["vmax"] = "speeddata";
    for (int z : {0, 1, 5, 10, 15, 20, 30, 40, 50, 60, 80, 100, 150, 200}) p[fmt::format("z{}", z)] = "zonedata";
    p["fine"] = "zonedata";
    p["tool0"] = "tooldata";
    p["wobj0"] = "wobjdata";
    p["load0"] = "loaddata";
    for (int r = 1; r <= 5; ++r) p[fmt::format("reg{}", r)] = "num";
    p["stempty"] = "string";
    return p;
  }();
  return m;
}

const std::set<std::string>& known_instructions() {
  static const std::set<std::string> s = {
      "movel", "movej", "movec", "moveabsj", "triggl", "triggj", "triggc", "triggio", "setdo", "set", "reset",
      "pulsedo", "setgo", "setao", "waittime", "tpwrite", "tpreadfk", "tpreadnum", "tperase", "stop", "exit",
      "break", "return", "confl", "confj", "singarea", "accset", "velset", "waitdi", "waitdo", "waituntil",
      "waitrob", "incr", "decr", "add", "clear", "errwrite", "stopmove", "startmove", "retry", "trynext", "raise",
      "goto", "pathacclim", "worldacclim", "actunit", "deactunit"};
  return s;
}

struct MotionSpec {
  std::vector<std::string> types, names;
};
const std::map<std::string, MotionSpec>& motions() {
  static const std::map<std::string, MotionSpec> m = {
      {"movel", {{"robtarget", "speeddata", "zonedata", "tooldata"}, {"ToPoint", "Speed", "Zone", "Tool"}}},
      {"movej", {{"robtarget", "speeddata", "zonedata", "tooldata"}, {"ToPoint", "Speed", "Zone", "Tool"}}},
      {"moveabsj", {{"jointtarget", "speeddata", "zonedata", "tooldata"}, {"ToJointPos", "Speed", "Zone", "Tool"}}},
      {"movec", {{"robtarget", "robtarget", "speeddata", "zonedata", "tooldata"},
                 {"CirPoint", "ToPoint", "Speed", "Zone", "Tool"}}},
      {"triggl", {{"robtarget", "speeddata", "triggdata", "zonedata", "tooldata"},
                  {"ToPoint", "Speed", "Trigg_1", "Zone", "Tool"}}},
      {"triggj", {{"robtarget", "speeddata", "triggdata", "zonedata", "tooldata"},
                  {"ToPoint", "Speed", "Trigg_1", "Zone", "Tool"}}},
      {"triggc", {{"robtarget", "robtarget", "speeddata", "triggdata", "zonedata", "tooldata"},
                  {"CirPoint", "ToPoint", "Speed", "Trigg_1", "Zone", "Tool"}}}};
  return m;
}

// Arguments: positional expressions and \switches.
struct Args {
  std::vector<std::vector<Tok>> pos;
  std::map<std::string, std::vector<Tok>> sw;  // lower-case switch name -> value tokens (may be empty)
};
Args split_args(const std::vector<Tok>& t, std::size_t from) {
  Args a;
  std::vector<std::vector<Tok>> segs(1);
  int depth = 0;
  for (std::size_t i = from; i < t.size(); ++i) {
    const std::string& x = t[i].text;
    if (t[i].kind == Tok::punct) {
      if (x == "(" || x == "[" || x == "{") ++depth;
      if (x == ")" || x == "]" || x == "}") --depth;
      if (x == "," && depth == 0) {
        segs.emplace_back();
        continue;
      }
    }
    segs.back().push_back(t[i]);
  }
  for (auto& seg : segs) {
    std::vector<Tok> positional;
    std::size_t i = 0;
    depth = 0;
    for (; i < seg.size(); ++i) {
      if (seg[i].kind == Tok::punct && seg[i].text == "\\" && depth == 0) break;
      if (seg[i].kind == Tok::punct && (seg[i].text == "(" || seg[i].text == "[")) ++depth;
      if (seg[i].kind == Tok::punct && (seg[i].text == ")" || seg[i].text == "]")) --depth;
      positional.push_back(seg[i]);
    }
    if (!positional.empty()) a.pos.push_back(positional);
    while (i < seg.size()) {  // seg[i] is '\'
      ++i;
      if (i >= seg.size() || seg[i].kind != Tok::ident) break;
      const std::string name = lower_text(seg[i++]);
      std::vector<Tok> value;
      if (i < seg.size() && seg[i].text == ":=") {
        ++i;
        depth = 0;
        while (i < seg.size() && !(seg[i].kind == Tok::punct && seg[i].text == "\\" && depth == 0)) {
          if (seg[i].text == "(" || seg[i].text == "[") ++depth;
          if (seg[i].text == ")" || seg[i].text == "]") --depth;
          value.push_back(seg[i++]);
        }
      }
      a.sw[name] = value;
    }
  }
  return a;
}


// ---- the checker ----------------------------------------------------------------------------
class RapidChecker {
 public:
  RapidChecker(const std::vector<const Source*>& files, const CheckProgramParams& p, Problems& out)
      : files_(files), p_(p), out_(out) {}

  void run() {
    std::vector<std::vector<Statement>> all;
    for (const Source* s : files_) all.push_back(statements(*s, p_, out_));
    for (std::size_t f = 0; f < files_.size(); ++f) collect(*files_[f], all[f]);
    // ActUnit anywhere in the task (the order of calls is not followed).
    for (const auto& st : all)
      for (const Statement& x : st)
        if (!x.t.empty() && x.t[0].kind == Tok::ident && lower_text(x.t[0]) == "actunit") act_unit_ = true;
    for (std::size_t f = 0; f < files_.size(); ++f) check_file(*files_[f], all[f]);
    if (!act_unit_missing_file_.empty())
      out_.push_back({act_unit_missing_file_, act_unit_missing_,
                      fmt::format("the program drives an external axis (eax_a set at {}) but never activates a "
                                  "mechanical unit (ActUnit)", eax_set_at_)});
  }

 private:
  void problem(const Source& s, int line, const std::string& m) { out_.push_back({s.name, line, m}); }

  // Pass 1: module-level declarations and routine names of every file (one task).
  void collect(const Source& s, const std::vector<Statement>& st) {
    int depth = 0;
    for (const Statement& x : st) {
      const std::string head = x.t.empty() || x.t[0].kind != Tok::ident ? "" : lower_text(x.t[0]);
      if (x.structural) {
        if (head == "proc" || head == "trap" || head == "func") {
          // PROC name( / FUNC type name( / TRAP name
          const std::size_t ni = head == "func" ? 2 : 1;
          if (ni < x.t.size() && x.t[ni].kind == Tok::ident) {
            const std::string key = lower(x.t[ni].text);
            const auto it = routines_.find(key);
            if (it != routines_.end())
              problem(s, x.line, fmt::format("routine '{}' is already declared at {}:{}", x.t[ni].text,
                                             it->second.file, it->second.line));
            else
              routines_[key] = {head, head, s.name, x.line, false, -1, {}};
          }
          ++depth;
        }
        if (head == "endproc" || head == "endtrap" || head == "endfunc") depth = std::max(0, depth - 1);
        continue;
      }
      if (depth > 0) continue;
      const auto d = parse_decl(x);
      if (!d || d->name.empty()) continue;
      const std::string key = lower(d->name);
      const auto it = globals_.find(key);
      if (it != globals_.end()) {
        problem(s, x.line, fmt::format("'{}' is already declared at {}:{}", d->name, it->second.file, it->second.line));
        continue;
      }
      Symbol sym{d->type, d->storage, s.name, x.line, false, -1, {}};
      if (d->type == "zonedata" && d->value) {
        std::size_t i = d->value;
        Node n;
        if (parse_aggregate(x.t, i, n) && n.items.size() == 7 && atom_bool(n.items[0]))
          sym.fine_zone = lower_text(n.items[0].atom[0]) == "true";
      }
      if ((d->type == "robtarget" || d->type == "jointtarget") && d->value) {
        std::size_t i = d->value;
        Node n;
        const std::size_t ex = d->type == "robtarget" ? 3 : 1;
        if (parse_aggregate(x.t, i, n) && n.list && n.items.size() == ex + 1 && n.items[ex].list &&
            !n.items[ex].items.empty()) {
          const auto v = atom_number(n.items[ex].items[0]);
          if (v) sym.eax = *v >= 8.9e9 ? 0 : 1;
          if (sym.eax == 1) eax_set_at_ = eax_set_at_.empty() ? fmt::format("{}:{}", s.name, x.line) : eax_set_at_;
        }
      }
      if (d->type == "wobjdata" && d->value) {
        std::size_t i = d->value;
        Node n;
        if (parse_aggregate(x.t, i, n) && n.list && n.items.size() == 5 && !n.items[2].list &&
            n.items[2].atom.size() == 1 && n.items[2].atom[0].kind == Tok::string)
          sym.ufmec = n.items[2].atom[0].text;
      }
      globals_[key] = sym;
    }
  }

  const Symbol* lookup(const std::string& name) const {
    const std::string key = lower(name);
    if (const auto it = locals_.find(key); it != locals_.end()) return &it->second;
    if (const auto it = globals_.find(key); it != globals_.end()) return &it->second;
    return nullptr;
  }

  void generic_tokens(const Source& s, const Statement& x) {
    for (const Tok& t : x.t) {
      if (t.kind == Tok::number) {
        double v = 0;
        if (!parse_number(t.text, v)) problem(s, t.line, fmt::format("malformed number '{}'", t.text));
        else if (!std::isfinite(v)) problem(s, t.line, fmt::format("number '{}' is not finite", t.text));
      } else if (t.kind == Tok::ident) {
        if (is_nonfinite_word(t.text)) problem(s, t.line, fmt::format("non-finite number '{}'", t.text));
        else if (t.text.size() > 32)
          problem(s, t.line, fmt::format("identifier '{}' has {} characters (RAPID allows 32)", t.text, t.text.size()));
      }
    }
  }

  void check_decl(const Source& s, const Statement& x, const Decl& d, bool local) {
    if (d.type == "?" || d.name.empty()) return problem(s, x.line, "malformed data declaration");
    if (local) {
      const std::string key = lower(d.name);
      if (locals_.count(key)) problem(s, x.line, fmt::format("'{}' is declared twice in this routine", d.name));
      locals_[key] = {d.type, d.storage, s.name, x.line, false, -1, {}};
    }
    if (d.storage == "const" && !d.value)
      problem(s, x.line, fmt::format("CONST '{}' has no value", d.name));
    if (!d.value) return;
    if (d.value < x.t.size() && x.t[d.value].text == "[") {
      std::size_t i = d.value;
      Node n;
      if (!parse_aggregate(x.t, i, n) || i != x.t.size()) {
        problem(s, x.line, fmt::format("{} {}: malformed aggregate value", d.type, d.name));
        return;
      }
      bool fine = false;
      AggregateCheck(s, x.line, fmt::format("{} {}", d.type, d.name), p_, out_).check(d.type, n, &fine);
    }
  }

  // Type check of one positional argument against `type`.
  void check_arg(const Source& s, int line, const std::string& instr, std::size_t k, const std::string& type,
                 const std::vector<Tok>& e, const MotionSpec& spec, bool* fine) {
    if (e.empty()) return;
    if (e[0].text == "[") {
      std::size_t i = 0;
      Node n;
      if (!parse_aggregate(e, i, n)) return problem(s, line, fmt::format("{}: malformed inline {}", instr, type));
      AggregateCheck(s, line, fmt::format("{} inline {}", instr, type), p_, out_).check(type, n, fine);
      return;
    }
    if (e.size() == 1 && e[0].text == "*") return;
    if (e[0].kind != Tok::ident) return;
    if (e.size() > 1 && e[1].text == "(") {  // a function: Offs(p10, ...), RelTool(...), CRobT()
      if (e.size() > 2 && e[2].kind == Tok::ident && (e.size() == 3 || e[3].text == "," || e[3].text == ")") &&
          !lookup(e[2].text) && !predefined().count(lower(e[2].text)))
        problem(s, line, fmt::format("{}: '{}' is not declared", instr, e[2].text));
      return;
    }
    if (e.size() > 1 && e[1].text != "{") return;  // an expression we do not evaluate
    const std::string key = lower(e[0].text);
    std::string have;
    bool fine_zone = false;
    if (const auto it = predefined().find(key); it != predefined().end()) {
      have = it->second;
      fine_zone = key == "fine";
    } else if (const Symbol* sym = lookup(e[0].text)) {
      have = sym->type;
      fine_zone = sym->fine_zone;
    } else {
      return problem(s, line, fmt::format("{} argument {} ({}): {} '{}' is not declared", instr, k + 1,
                                          spec.names[k], type, e[0].text));
    }
    if (have != type) {
      std::string order;
      for (const auto& nm : spec.names) order += (order.empty() ? "" : ", ") + nm;
      problem(s, line, fmt::format("{} argument {} ({}) is '{}', a {}, not a {} (argument order: {})", instr, k + 1,
                                   spec.names[k], e[0].text, have, type, order));
    }
    if (fine && type == "zonedata") *fine = fine_zone;
  }

  void check_ref(const Source& s, int line, const std::string& instr, const std::vector<Tok>& e,
                 const std::string& type) {
    if (e.size() != 1 || e[0].kind != Tok::ident) return;
    const auto pre = predefined().find(lower(e[0].text));
    const Symbol* sym = lookup(e[0].text);
    const std::string have = pre != predefined().end() ? pre->second : sym ? sym->type : "";
    if (have.empty()) problem(s, line, fmt::format("{}: {} '{}' is not declared", instr, type, e[0].text));
    else if (have != type) problem(s, line, fmt::format("{}: '{}' is a {}, not a {}", instr, e[0].text, have, type));
  }

  std::optional<double> number_arg(const std::vector<Tok>& e) {
    Node n;
    n.atom = e;
    return atom_number(n);
  }

  void instruction(const Source& s, const Statement& x) {
    const auto& t = x.t;
    if (t.empty()) return;
    // Assignment: name [{i}] := expr
    std::size_t lhs_end = 1;  // name, then {index} and .component parts
    while (lhs_end < t.size()) {
      if (t[lhs_end].text == ".") {
        lhs_end += 2;
      } else if (t[lhs_end].text == "{") {
        while (lhs_end < t.size() && t[lhs_end].text != "}") ++lhs_end;
        ++lhs_end;
      } else {
        break;
      }
    }
    if (lhs_end < t.size() && t[lhs_end].text == ":=")
      {
        if (t[0].kind == Tok::ident && !is_nonfinite_word(t[0].text)) {
          const Symbol* sym = lookup(t[0].text);
          if (!sym && !predefined().count(lower(t[0].text)))
            problem(s, x.line, fmt::format("assignment to undeclared '{}'", t[0].text));
          else if (sym && sym->storage == "const")
            problem(s, x.line, fmt::format("assignment to CONST '{}'", t[0].text));
        }
        return;
      }
    if (t[0].kind != Tok::ident) return problem(s, x.line, "statement does not start with a name");
    const std::string name = lower_text(t[0]);
    const Args a = split_args(t, 1);
    if (const auto m = motions().find(name); m != motions().end()) {
      const MotionSpec& spec = m->second;
      if (a.pos.size() != spec.types.size()) {
        std::string order;
        for (const auto& nm : spec.names) order += (order.empty() ? "" : ", ") + nm;
        problem(s, x.line, fmt::format("{} takes {} arguments ({}), found {}", t[0].text, spec.types.size(), order,
                                       a.pos.size()));
      }
      bool fine = false;
      for (std::size_t k = 0; k < std::min(a.pos.size(), spec.types.size()); ++k)
        check_arg(s, x.line, t[0].text, k, spec.types[k], a.pos[k], spec, &fine);
      if (const auto w = a.sw.find("wobj"); w != a.sw.end()) check_ref(s, x.line, t[0].text, w->second, "wobjdata");
      // External axes: once any target sets eax_a the axis is driven, and every target moved to
      // must give its position; a work object moved by a unit needs it on every target.
      for (std::size_t k = 0; k < std::min(a.pos.size(), spec.types.size()); ++k) {
        const auto& e = a.pos[k];
        if ((spec.types[k] != "robtarget" && spec.types[k] != "jointtarget") || e.size() != 1 || e[0].kind != Tok::ident)
          continue;
        const Symbol* sym = lookup(e[0].text);
        if (!sym || sym->eax != 0) continue;
        std::string moved_by;
        if (const auto w = a.sw.find("wobj"); w != a.sw.end() && w->second.size() == 1)
          if (const Symbol* wo = lookup(w->second[0].text); wo && !wo->ufmec.empty()) moved_by = wo->ufmec;
        if (!moved_by.empty())
          problem(s, x.line, fmt::format("{}: '{}' has no external axis position (eax_a 9E9) but the work object is "
                                         "moved by unit {}", t[0].text, e[0].text, moved_by));
        else if (!eax_set_at_.empty())
          problem(s, x.line, fmt::format("{}: '{}' has no external axis position (eax_a 9E9) but the program drives "
                                         "one (eax_a set at {})", t[0].text, e[0].text, eax_set_at_));
      }
      if (!eax_set_at_.empty() && !act_unit_ && act_unit_missing_file_.empty())
        act_unit_missing_file_ = s.name, act_unit_missing_ = x.line;  // the first motion
      for (int k = 2; k <= 8; ++k)
        if (const auto w = a.sw.find(fmt::format("t{}", k)); w != a.sw.end())
          check_ref(s, x.line, t[0].text, w->second, "triggdata");
      if (a.sw.count("inpos")) fine = true;
      last_motion_ = x.line;
      last_fine_ = fine;
      return;
    }
    if (name == "setdo" || name == "set" || name == "reset" || name == "pulsedo" || name == "setgo" ||
        name == "setao") {
      const std::size_t want = (name == "set" || name == "reset" || name == "pulsedo") ? 1 : 2;
      if (a.pos.size() != want)
        problem(s, x.line, fmt::format("{} takes {} argument{}, found {}", t[0].text, want, want == 1 ? "" : "s",
                                       a.pos.size()));
      if (last_motion_ > 0 && !last_fine_)
        problem(s, x.line, fmt::format("{} right after the fly-by move at line {}: the output switches ahead of the "
                                       "robot (use TriggIO + TriggL, or make that point fine)", t[0].text,
                                       last_motion_));
      return;
    }
    if (name == "triggio") {
      if (a.pos.size() != 3)
        return problem(s, x.line, fmt::format("TriggIO takes 3 arguments (TriggData, Distance, SetValue), found {}",
                                              a.pos.size()));
      check_ref(s, x.line, "TriggIO", a.pos[0], "triggdata");
      if (const auto d = number_arg(a.pos[1]); d && !(*d >= 0))
        problem(s, x.line, "TriggIO distance must be >= 0");
      if (!a.sw.count("dop") && !a.sw.count("gop") && !a.sw.count("aop") && !a.sw.count("procid"))
        problem(s, x.line, "TriggIO needs \\DOp, \\GOp, \\AOp or \\ProcID");
      return;
    }
    if (name == "waittime") {
      if (a.pos.size() != 1) return problem(s, x.line, "WaitTime takes 1 argument (Time)");
      if (const auto d = number_arg(a.pos[0]); d && !(*d >= 0)) problem(s, x.line, "WaitTime must be >= 0");
      if (a.sw.count("inpos")) last_fine_ = true;  // the robot stands still after it
      return;
    }
    if (name == "actunit" || name == "deactunit") {
      if (a.pos.size() != 1 || a.pos[0].size() != 1 || a.pos[0][0].kind != Tok::ident)
        problem(s, x.line, fmt::format("{} takes 1 argument (MechUnit)", t[0].text));
      if (name == "actunit") act_unit_ = true;
      return;
    }
    if (name == "waitdi" || name == "waitdo") {
      if (a.pos.size() != 2) problem(s, x.line, fmt::format("{} takes 2 arguments (Signal, Value), found {}", t[0].text, a.pos.size()));
      last_fine_ = true;  // waits in the program, the robot stands
      return;
    }
    if (name == "waitrob") {
      last_fine_ = true;
      return;
    }
    if (name == "tpreadfk") {
      if (a.pos.size() != 7)
        return problem(s, x.line, fmt::format("TPReadFK takes 7 arguments (Answer, Text, FK1..FK5), found {}",
                                              a.pos.size()));
      check_ref(s, x.line, "TPReadFK", a.pos[0], "num");
      return;
    }
    if (name == "confl" || name == "confj") {
      if (!a.sw.count("on") && !a.sw.count("off")) problem(s, x.line, fmt::format("{} needs \\On or \\Off", t[0].text));
      return;
    }
    if (name == "singarea") {
      if (a.sw.empty()) problem(s, x.line, "SingArea needs \\Wrist, \\LockAxis4 or \\Off");
      return;
    }
    if (known_instructions().count(name)) return;
    last_motion_ = 0;  // a routine call: how the robot arrives back here is not known
    if (!routines_.count(name))
      problem(s, x.line, fmt::format("call of undeclared routine '{}'", t[0].text));
    else if (routines_.at(name).type != "proc" && routines_.at(name).type != "trap")
      problem(s, x.line, fmt::format("'{}' is a function, not a procedure", t[0].text));
  }

  void check_file(const Source& s, const std::vector<Statement>& st) {
    check_trailing_newline(s, out_);
    const std::size_t nlines = s.lines.size();
    if (nlines > p_.max_module_lines)
      problem(s, static_cast<int>(p_.max_module_lines + 1),
              fmt::format("module has {} lines (limit {}): split it", nlines, p_.max_module_lines));
    int module_line = 0, routine_line = 0;
    std::string module_name, routine_kind, routine_name;
    bool module_closed = false, seen_routine = false, routine_statement = false;
    std::vector<std::pair<std::string, int>> blocks;
    int modules = 0;
    const auto close_routine = [&](int at, bool matched) {
      for (const auto& [kw, ln] : blocks) problem(s, ln, fmt::format("{} has no END{}", kw, kw));
      blocks.clear();
      if (!matched) problem(s, routine_line, fmt::format("{} {} has no END{}", routine_kind, routine_name, routine_kind));
      (void)at;
      routine_kind.clear();
      locals_.clear();
    };
    for (const Statement& x : st) {
      generic_tokens(s, x);
      const std::string head = x.t.empty() || x.t[0].kind != Tok::ident ? "" : lower_text(x.t[0]);
      if (module_closed) {
        problem(s, x.line, "text after ENDMODULE");
        continue;
      }
      if (x.structural && head == "module") {
        ++modules;
        if (module_line) {
          problem(s, x.line, "a second MODULE in one file");
          continue;
        }
        module_line = x.line;
        module_name = x.t.size() > 1 ? x.t[1].text : "";
        if (module_name.empty()) problem(s, x.line, "MODULE without a name");
        continue;
      }
      if (!module_line) {
        problem(s, x.line, "text before MODULE");
        continue;
      }
      if (x.structural && head == "endmodule") {
        if (!routine_kind.empty()) close_routine(x.line, false);
        module_closed = true;
        continue;
      }
      if (x.structural && (head == "proc" || head == "func" || head == "trap")) {
        if (!routine_kind.empty()) close_routine(x.line, false);
        const std::string up = head == "proc" ? "PROC" : head == "func" ? "FUNC" : "TRAP";
        routine_kind = up;
        const std::size_t ni = head == "func" ? 2 : 1;
        routine_name = ni < x.t.size() ? x.t[ni].text : "?";
        routine_line = x.line;
        routine_statement = false;
        seen_routine = true;
        last_motion_ = 0;
        last_fine_ = true;
        continue;
      }
      if (x.structural && (head == "endproc" || head == "endfunc" || head == "endtrap")) {
        const std::string kind = head.substr(3);
        if (routine_kind.empty()) {
          problem(s, x.line, fmt::format("{} without {}", x.t[0].text, kind));
          continue;
        }
        if (lower(routine_kind) != kind)
          problem(s, x.line, fmt::format("{} closes {} {}", x.t[0].text, routine_kind, routine_name));
        close_routine(x.line, true);
        continue;
      }
      if (x.structural) {
        if (routine_kind.empty()) {
          problem(s, x.line, fmt::format("{} outside a routine", x.t[0].text));
          continue;
        }
        routine_statement = true;
        static const std::map<std::string, std::string> closes = {
            {"endif", "IF"}, {"endfor", "FOR"}, {"endwhile", "WHILE"}, {"endtest", "TEST"}};
        if (head == "if" || head == "for" || head == "while" || head == "test") {
          std::string up = head;
          for (char& c : up) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
          blocks.emplace_back(up, x.line);
        } else if (const auto c = closes.find(head); c != closes.end()) {
          if (blocks.empty() || blocks.back().first != c->second)
            problem(s, x.line, fmt::format("{} without {}", x.t[0].text, c->second));
          else
            blocks.pop_back();
        } else if ((head == "else" || head == "elseif") && (blocks.empty() || blocks.back().first != "IF")) {
          problem(s, x.line, fmt::format("{} without IF", x.t[0].text));
        }
        last_motion_ = 0;  // control flow: the previous move is not known here
        continue;
      }
      const auto d = parse_decl(x);
      if (routine_kind.empty()) {
        if (!d) {
          problem(s, x.line, "statement outside a routine");
          continue;
        }
        if (seen_routine)
          problem(s, x.line, fmt::format("data declaration '{}' after the routines (declare data first)", d->name));
        check_decl(s, x, *d, false);
        continue;
      }
      if (d) {
        if (routine_statement)
          problem(s, x.line, fmt::format("declaration '{}' after statements of {} {}", d->name, routine_kind,
                                         routine_name));
        check_decl(s, x, *d, true);
        continue;
      }
      routine_statement = true;
      instruction(s, x);
    }
    if (!module_line) problem(s, 1, "no MODULE");
    else if (!module_closed) {
      if (!routine_kind.empty()) close_routine(0, false);
      problem(s, module_line, fmt::format("MODULE {} has no ENDMODULE", module_name));
    }
  }

  const std::vector<const Source*>& files_;
  const CheckProgramParams& p_;
  Problems& out_;
  std::map<std::string, Symbol> globals_, routines_, locals_;
  int last_motion_ = 0;
  bool last_fine_ = true;
  std::string eax_set_at_;  // where a target first sets eax_a ("" none)
  bool act_unit_ = false;
  int act_unit_missing_ = 0;
  std::string act_unit_missing_file_;
};

}  // namespace

void check_rapid(const std::vector<const Source*>& files, const CheckProgramParams& p, Problems& out) {
  RapidChecker(files, p, out).run();
}

}  // namespace cleanpath::check_detail
