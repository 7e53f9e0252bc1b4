#include "post/common.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>

#include "cleanpath/core/error.hpp"

namespace cleanpath::post_detail {

std::string fixed(double v, int decimals) {
  std::string s = fmt::format("{:.{}f}", v, decimals);
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

std::string name_number(double v, int decimals) {
  std::string s = fixed(v, decimals);
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  for (char& c : s)
    if (c == '.') c = '_';
  return s;
}

Eigen::Quaterniond canonical(const Eigen::Quaterniond& q) {
  Eigen::Quaterniond u = q.normalized();
  if (u.w() < 0) u.coeffs() = -u.coeffs();
  return u;
}

Eigen::Quaterniond rounded_unit(const Eigen::Quaterniond& q, int decimals) {
  const double scale = std::pow(10.0, decimals);
  Eigen::Quaterniond u = canonical(q);
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = 0; i < 4; ++i) u.coeffs()[i] = std::round(u.coeffs()[i] * scale) / scale;
    u.normalize();  // the renormalised value is what gets printed (and rounded once more there)
  }
  return u;
}

bool is_identifier(std::string_view s, std::size_t max_len) {
  if (s.empty() || s.size() > max_len) return false;
  const auto alpha = [](char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); };
  if (!alpha(s[0])) return false;
  for (char c : s)
    if (!alpha(c) && !(c >= '0' && c <= '9') && c != '_') return false;
  return true;
}

namespace {
bool finite3(const Eigen::Vector3d& v) { return v.allFinite(); }
}  // namespace

void validate(const Program& p, const std::string& dialect, std::size_t max_ident) {
  const auto bad = [&](const std::string& what) { fail(fmt::format("post {}: {}", dialect, what)); };
  const auto ident = [&](const std::string& s, const char* what) {
    if (!is_identifier(s, max_ident))
      bad(fmt::format("{} '{}' is not an identifier of at most {} characters (letter, then letters, "
                      "digits, _)", what, s, max_ident));
  };
  ident(p.name, "program name");
  ident(p.tool.name, "tool name");
  ident(p.wobj_name, "work object name");
  ident(p.laser_signal, "laser signal");
  if (p.routines.empty()) bad("the program has no routine");
  if (!finite3(p.tool.tcp_mm) || !finite3(p.tool.cog_mm) || !std::isfinite(p.tool.mass_kg) ||
      !p.tool.tcp_orientation.coeffs().allFinite() || p.tool.tcp_orientation.norm() < 1e-9)
    bad("the tool has a non-finite or degenerate value");
  if (!p.base_to_wobj.matrix().allFinite()) bad("base_to_wobj is not finite");
  if (!std::isfinite(p.zone_mm) || p.zone_mm < 0) bad(fmt::format("zone_mm {} is not >= 0", p.zone_mm));
  if (!std::isfinite(p.travel_speed_mm_s) || p.travel_speed_mm_s <= 0)
    bad(fmt::format("travel_speed_mm_s {} is not > 0", p.travel_speed_mm_s));
  if (p.laser_output < 1) bad(fmt::format("laser_output {} is not >= 1", p.laser_output));
  if (p.ur_laser_output < 0 || p.ur_laser_output > 7) bad(fmt::format("ur_laser_output {} is not in [0, 7]", p.ur_laser_output));
  if (p.ur_laser_ready_input < -1 || p.ur_laser_ready_input > 7)
    bad(fmt::format("ur_laser_ready_input {} is not in [-1, 7]", p.ur_laser_ready_input));
  if (p.laser_ready_input < 0) bad(fmt::format("laser_ready_input {} is not >= 0", p.laser_ready_input));
  if (!p.laser_ready.empty()) ident(p.laser_ready, "laser-ready signal");
  if (p.turntable.present) {
    ident(p.turntable.unit, "turntable unit");
    if (!p.turntable.base_to_table.matrix().allFinite()) bad("the turntable frame is not finite");
  }
  for (double h : p.home_deg)
    if (!std::isfinite(h)) bad("home_deg has a non-finite joint");
  for (std::size_t r = 0; r < p.routines.size(); ++r) {
    const Routine& rt = p.routines[r];
    ident(rt.name, "routine name");
    for (std::size_t o = 0; o < r; ++o) {
      std::string a = rt.name, b = p.routines[o].name;
      for (char& c : a) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      for (char& c : b) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (a == b) bad(fmt::format("two routines are named '{}'", rt.name));
    }
    if (rt.name == "main") bad("a routine may not be called 'main'");
    if (!std::isfinite(rt.turn_deg)) bad(fmt::format("routine {}: turn_deg is not finite", rt.name));
    if (rt.targets.empty()) bad(fmt::format("routine {} has no target", rt.name));
    for (std::size_t i = 0; i < rt.targets.size(); ++i) {
      const ProgramTarget& t = rt.targets[i];
      const auto where = [&] { return fmt::format("routine {} target {}", rt.name, i + 1); };
      if (!finite3(t.position)) bad(fmt::format("{}: position is not finite", where()));
      if (!t.orientation.coeffs().allFinite() || t.orientation.norm() < 1e-9)
        bad(fmt::format("{}: orientation is not a finite non-zero quaternion", where()));
      if (!std::isfinite(t.speed_mm_s) || t.speed_mm_s <= 0)
        bad(fmt::format("{}: speed {} mm/s is not > 0", where(), t.speed_mm_s));
      if (!std::isfinite(t.table_deg)) bad(fmt::format("{}: table angle is not finite", where()));
      if (!std::isfinite(t.dwell_s) || t.dwell_s < 0)
        bad(fmt::format("{}: dwell {} s is not >= 0", where(), t.dwell_s));
    }
  }
}

Eigen::Isometry3d wobj_on_table(const Program& p, double table_deg) {
  if (!p.turntable.present) return p.base_to_wobj;
  const Eigen::Isometry3d& b = p.turntable.base_to_table;
  return b * Eigen::AngleAxisd(table_deg * 3.14159265358979323846 / 180, Eigen::Vector3d::UnitZ()) * b.inverse() *
         p.base_to_wobj;
}

std::string to_ascii(const std::string& s) {
  std::string o;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      o += (c < 0x20 && c != '\t') ? ' ' : static_cast<char>(c);
      continue;
    }
    // One '?' per UTF-8 sequence; superscripts two and three keep their digit.
    std::size_t len = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC0 ? 2 : 1;
    if (c == 0xC2 && i + 1 < s.size() && (s[i + 1] == '\xB2' || s[i + 1] == '\xB3'))
      o += s[i + 1] == '\xB2' ? '2' : '3';
    else
      o += '?';
    i += std::min(len, s.size() - i) - 1;
  }
  return o;
}

std::vector<std::string> header_lines(const Program& p, bool ascii) {
  std::vector<std::string> out;
  if (!p.warning.empty()) out.push_back(ascii ? to_ascii(p.warning) : p.warning);  // first, where it is seen
  for (const std::string& h : p.header) {
    std::size_t start = 0;
    while (true) {
      const std::size_t nl = h.find('\n', start);
      std::string line = h.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      out.push_back(ascii ? to_ascii(line) : line);
      if (nl == std::string::npos) break;
      start = nl + 1;
    }
  }
  return out;
}

}  // namespace cleanpath::post_detail
