// The SYS.cfg fragment checker (post/check.hpp): what a controller needs of the event-routine and
// module-loading rows our RAPID writer emits (and people write by hand).
#include <fmt/format.h>

#include <map>
#include <set>

#include "post/check_detail.hpp"

namespace cleanpath::check_detail {
namespace {

std::string_view trim(std::string_view v) {
  while (!v.empty() && (v.front() == ' ' || v.front() == '\t')) v.remove_prefix(1);
  while (!v.empty() && (v.back() == ' ' || v.back() == '\t')) v.remove_suffix(1);
  return v;
}

/// "-Name "value" -Flag -Other "v"" -> {name: value, flag: ""} (names lower case); false when a
/// quoted value is not closed.
bool attributes(std::string_view row, std::map<std::string, std::string>& out) {
  std::size_t i = 0;
  while (i < row.size()) {
    while (i < row.size() && (row[i] == ' ' || row[i] == '\t')) ++i;
    if (i >= row.size()) break;
    if (row[i] != '-') return false;
    std::size_t j = i + 1;
    while (j < row.size() && row[j] != ' ' && row[j] != '\t') ++j;
    const std::string name = lower(row.substr(i + 1, j - i - 1));
    while (j < row.size() && (row[j] == ' ' || row[j] == '\t')) ++j;
    std::string value;
    if (j < row.size() && row[j] == '"') {
      const std::size_t close = row.find('"', j + 1);
      if (close == std::string_view::npos) return false;
      value = std::string(row.substr(j + 1, close - j - 1));
      j = close + 1;
    } else if (j < row.size() && row[j] != '-') {
      std::size_t k = j;
      while (k < row.size() && row[k] != ' ' && row[k] != '\t') ++k;
      value = std::string(row.substr(j, k - j));
      j = k;
    }
    out[name] = value;
    i = j;
  }
  return true;
}

}  // namespace

void check_cfg(const Source& s, const std::vector<const Source*>& rapid, Problems& out) {
  check_trailing_newline(s, out);
  // What the RAPID files given with it declare: modules, and PROCs with their parameter lists.
  std::set<std::string> modules;
  std::map<std::string, bool> procs;  // lower name -> has no parameters
  for (const Source* r : rapid)
    for (std::string_view l : r->lines) {
      const std::string_view t = trim(l);
      const std::string head = lower(t.substr(0, t.find_first_of(" \t(")));
      if (head != "module" && head != "proc") continue;
      std::string_view rest = trim(t.substr(head.size()));
      const std::size_t end = rest.find_first_of(" \t(");
      const std::string name = lower(rest.substr(0, end));
      if (head == "module") {
        modules.insert(name);
      } else {
        const std::size_t open = rest.find('('), close = rest.find(')');
        procs[name] = open != std::string_view::npos && close != std::string_view::npos &&
                      trim(rest.substr(open + 1, close - open - 1)).empty();
      }
    }
  const bool cross = !rapid.empty();
  static const std::set<std::string> kShelves = {"power_on", "start", "stop", "qstop", "restart", "reset", "step"};
  if (s.lines.empty() || lower(s.lines[0]).rfind("sys:cfg_", 0) != 0) {
    out.push_back({s.name, 1, "a SYS.cfg file starts with its header SYS:CFG_1.0:<version>::"});
    return;
  }
  std::string type, type_shown;  // the current record type (lower case, as written)
  for (std::size_t li = 1; li < s.lines.size(); ++li) {
    const int ln = static_cast<int>(li + 1);
    std::string row(trim(s.lines[li]));
    while (!row.empty() && row.back() == '\\' && li + 1 < s.lines.size()) {  // continued on the next line
      row.pop_back();
      row += " ";
      row += trim(s.lines[++li]);
    }
    if (row.empty()) continue;
    if (row[0] == '#') {
      type.clear();  // '#' ends a type's rows
      continue;
    }
    if (row.back() == ':' && row[0] != '-') {
      type_shown = row.substr(0, row.size() - 1);
      type = lower(type_shown);
      continue;
    }
    if (row[0] != '-') {
      out.push_back({s.name, ln, fmt::format("'{}' is neither a type (NAME:) nor a row of attributes (-Name \"value\")", row)});
      continue;
    }
    if (type.empty()) {
      out.push_back({s.name, ln, "a row before its type (e.g. CAB_EXEC_HOOKS:)"});
      continue;
    }
    std::map<std::string, std::string> a;
    if (!attributes(row, a)) {
      out.push_back({s.name, ln, "malformed row: a quoted value is not closed, or text outside -Name \"value\""});
      continue;
    }
    const auto need = [&](const char* key, const char* shown) {
      if (a.count(key) && !a[key].empty()) return true;
      out.push_back({s.name, ln, fmt::format("{} row without -{}", type_shown, shown)});
      return false;
    };
    if (type == "cab_exec_hooks") {
      if (need("routine", "Routine") && cross) {
        const auto it = procs.find(lower(a["routine"]));
        if (it == procs.end())
          out.push_back({s.name, ln, fmt::format("event routine '{}' is not a PROC of the RAPID files checked with it",
                                                 a["routine"])});
        else if (!it->second)
          out.push_back({s.name, ln, fmt::format("event routine '{}' takes parameters (an event routine takes none)",
                                                 a["routine"])});
      }
      if (need("shelf", "Shelf") && !kShelves.count(lower(a["shelf"])))
        out.push_back({s.name, ln, fmt::format("-Shelf \"{}\" is not an event (POWER_ON, START, STOP, QSTOP, RESTART, RESET, "
                                               "STEP)", a["shelf"])});
      if (!a.count("alltask") && !a.count("allmotiontask")) need("task", "Task");
    } else if (type == "cab_task_modules") {
      need("file", "File");
      if (need("modname", "ModName") && cross && !modules.count(lower(a["modname"])))
        out.push_back({s.name, ln, fmt::format("module '{}' is not among the RAPID files checked with it", a["modname"])});
    }
  }
}

}  // namespace cleanpath::check_detail
