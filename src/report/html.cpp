// report.html: the page shell and viewer bundle (compiled in, report/assets.hpp) filled with the plan
// and the cloud (see report/html.hpp).
#include "cleanpath/report/html.hpp"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/random.hpp"
#include "cleanpath/report/preview.hpp"
#include "cleanpath/segment/layers.hpp"
#include "report/assets.hpp"

namespace cleanpath::report {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string base64(const void* data, std::size_t n) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* b = static_cast<const unsigned char*>(data);
  std::string out;
  out.reserve((n + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < n; i += 3) {
    const std::uint32_t v = (std::uint32_t{b[i]} << 16) | (std::uint32_t{b[i + 1]} << 8) | b[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < n) {
    const std::uint32_t v = (std::uint32_t{b[i]} << 16) | (i + 1 < n ? std::uint32_t{b[i + 1]} << 8 : 0u);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < n ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

template <typename T>
std::string base64_of(const std::vector<T>& v) {
  return base64(v.data(), v.size() * sizeof(T));
}

// JSON text safe inside <script type="application/json">: '<' only occurs inside JSON strings,
// where \u003c means the same, so no "</script>" or "<!--" can end or confuse the element.
std::string script_json(const nlohmann::json& j) {
  const std::string s = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  std::string out;
  out.reserve(s.size() + 64);
  for (const char c : s) {
    if (c == '<')
      out += "\\u003c";
    else
      out += c;
  }
  return out;
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

bool is_vec3(const nlohmann::json& v) {
  if (!v.is_array() || v.size() != 3) return false;
  for (const auto& x : v)
    if (!x.is_number() || !std::isfinite(x.get<double>())) return false;
  return true;
}

// The cloud block of the page (see viewer/src/data.js for the layout).
nlohmann::json cloud_block(const ReportCloud& c, std::size_t total) {
  const std::size_t n = c.size();
  Eigen::Vector3f lo = Eigen::Vector3f::Zero(), hi = Eigen::Vector3f::Zero();
  if (n > 0) {
    lo = hi = c.points[0];
    for (const auto& p : c.points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  std::vector<std::uint16_t> q(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      const float span = hi[a] - lo[a];
      const double t = span > 0 ? (c.points[i][a] - lo[a]) / double(span) : 0.0;
      q[3 * i + static_cast<std::size_t>(a)] = static_cast<std::uint16_t>(std::lround(std::clamp(t, 0.0, 1.0) * 65535.0));
    }
  nlohmann::json j;
  j["n"] = n;
  j["total"] = total;
  j["bbox"] = {{"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}};
  j["positions"] = base64_of(q);
  // Slice ids: 16 bits (65535 = none) when they fit, else 32 bits (-1 = none).
  const int max_id = c.slice.empty() ? -1 : *std::max_element(c.slice.begin(), c.slice.end());
  if (max_id < 65535) {
    std::vector<std::uint16_t> slice(n, 65535);
    for (std::size_t i = 0; i < c.slice.size(); ++i)
      if (c.slice[i] >= 0) slice[i] = static_cast<std::uint16_t>(c.slice[i]);
    j["slice16"] = base64_of(slice);
  } else {
    std::vector<std::int32_t> slice(c.slice.begin(), c.slice.end());
    for (auto& s : slice) s = std::max(s, -1);
    j["slice"] = base64_of(slice);
  }
  if (!c.coverage.empty()) {
    std::vector<std::uint8_t> cov(n);
    for (std::size_t i = 0; i < n; ++i) cov[i] = static_cast<std::uint8_t>(std::clamp(c.coverage[i], 0, 255));
    j["coverage"] = base64_of(cov);
  }
  if (!c.standoff_mm.empty()) {  // 0.01 mm steps, clamped to +-327.67 mm
    std::vector<std::int16_t> e(n);
    for (std::size_t i = 0; i < n; ++i)
      e[i] = static_cast<std::int16_t>(std::lround(std::clamp(double(c.standoff_mm[i]), -327.67, 327.67) * 100.0));
    j["standoff_cmm"] = base64_of(e);
  }
  if (!c.unfolded.empty()) {  // 16 bits over the (u, v) range, like the positions
    Eigen::Vector2f a = c.unfolded[0], b = c.unfolded[0];
    for (const auto& uv : c.unfolded) {
      a = a.cwiseMin(uv);
      b = b.cwiseMax(uv);
    }
    std::vector<std::uint16_t> uv(2 * n);
    for (std::size_t i = 0; i < n; ++i)
      for (int k = 0; k < 2; ++k) {
        const float span = b[k] - a[k];
        const double t = span > 0 ? (c.unfolded[i][k] - a[k]) / double(span) : 0.0;
        uv[2 * i + static_cast<std::size_t>(k)] = static_cast<std::uint16_t>(std::lround(std::clamp(t, 0.0, 1.0) * 65535.0));
      }
    j["unfolded"] = base64_of(uv);
    j["unfolded_range"] = {{"min", {a.x(), a.y()}}, {"max", {b.x(), b.y()}}};
  }
  return j;
}

// The keys of a target the page leaves out: the viewer shows none of them (plan.json has them).
constexpr const char* kDroppedTargetKeys[] = {"slice",     "fine",     "measured", "standoff_mm",
                                              "reachable", "roll_deg", "dwell_s",  "touch_up"};

// Target keys that go to the page as columns (viewer/src/data.js documents the layout). Numbers as
// float32 (7 significant digits: 0.0001 mm at 2 m, where the viewer shows 0.01 mm, 4 decimals of a
// quaternion, 0.01 deg of a joint), integers as 16 or 32 bits, booleans as bytes.
enum class ColumnType { f32, integer, string, boolean };
struct ColumnSpec {
  const char* key;
  ColumnType type;
  std::size_t width;  // numbers per target (f32 only; 1 = a number, else an array of that size)
};
constexpr ColumnSpec kTargetColumns[] = {
    {"index", ColumnType::integer, 1},      {"kind", ColumnType::string, 1},
    {"layer", ColumnType::integer, 1},      {"region", ColumnType::integer, 1},
    {"laser", ColumnType::boolean, 1},      {"speed_mm_s", ColumnType::f32, 1},
    {"position", ColumnType::f32, 3},       {"quaternion", ColumnType::f32, 4},
    {"position_part", ColumnType::f32, 3},  {"tool_point_part", ColumnType::f32, 3},
    {"tool_axis_part", ColumnType::f32, 3}, {"joints_deg", ColumnType::f32, 6},
    {"table_deg", ColumnType::f32, 1},
};

bool fits_f32(const nlohmann::json& v) {
  if (!v.is_number()) return false;
  const double x = v.get<double>();
  return std::isfinite(x) && std::isfinite(static_cast<float>(x));
}

// Whether `v` can be a value of column `c` (else the target keeps it as JSON, "extra").
bool fits(const ColumnSpec& c, const nlohmann::json& v) {
  switch (c.type) {
    case ColumnType::f32:
      if (c.width == 1) return fits_f32(v);
      return v.is_array() && v.size() == c.width && std::all_of(v.begin(), v.end(), fits_f32);
    case ColumnType::integer:  // INT32_MIN is the 32-bit column's "absent"
      if (v.is_number_unsigned()) return v.get<std::uint64_t>() <= std::uint64_t{std::numeric_limits<std::int32_t>::max()};
      return v.is_number_integer() && v.get<std::int64_t>() > std::numeric_limits<std::int32_t>::min() &&
             v.get<std::int64_t>() <= std::numeric_limits<std::int32_t>::max();
    case ColumnType::string: return v.is_string();
    case ColumnType::boolean: return v.is_boolean();
  }
  return false;
}

// Fractional numbers rounded to 1e-4 (the viewer shows at most 4 decimals): for the few target
// values that do not fit a column and stay JSON.
void round_numbers(nlohmann::json& v) {
  if (v.is_number_float()) {
    const double x = v.get<double>();
    if (std::isfinite(x) && std::abs(x) < 1e11) v = std::round(x * 1e4) / 1e4;
  } else if (v.is_array() || v.is_object()) {
    for (auto& e : v) round_numbers(e);
  }
}

// The value a column gives the viewer for a target's `v` (which fits(c, v)): numbers at float32.
nlohmann::json column_value(const ColumnSpec& c, const nlohmann::json& v) {
  if (c.type != ColumnType::f32) return v;
  if (c.width == 1) return double(static_cast<float>(v.get<double>()));
  nlohmann::json a = nlohmann::json::array();
  for (const auto& x : v) a.push_back(double(static_cast<float>(x.get<double>())));
  return a;
}

// The targets block of the page: the plan's targets as columns, a column per key of kTargetColumns
// that some target has, with an "absent" sentinel for the targets without it (so a missing key
// stays missing: an uncalibrated plan has no joints, an unreachable target neither).
nlohmann::json targets_block(const nlohmann::json& targets) {
  const std::size_t n = targets.size();
  nlohmann::json columns = nlohmann::json::array();
  // Per target, the keys a column took (the rest goes to "extra").
  std::vector<std::vector<const char*>> taken(n);
  for (const ColumnSpec& c : kTargetColumns) {
    std::vector<std::optional<nlohmann::json>> v(n);  // the column's value per target, if any
    bool any = false;
    for (std::size_t i = 0; i < n; ++i) {
      const auto it = targets[i].find(c.key);
      if (it != targets[i].end() && fits(c, *it)) {
        v[i] = column_value(c, *it);
        any = true;
      }
    }
    if (!any) continue;
    nlohmann::json col = {{"key", c.key}};
    // A scalar key with at most 255 different values (the kinds; a plan's few speeds, table angles,
    // layers, regions) as uint8 codes into the list of its values (255 = absent): 1 byte a target.
    // Strings past the 255th different one stay JSON.
    std::vector<nlohmann::json> values;
    std::map<nlohmann::json, std::uint8_t> code;
    if (c.width == 1 && c.type != ColumnType::boolean) {
      for (std::size_t i = 0; i < n && values.size() <= 255; ++i)
        if (v[i] && code.try_emplace(*v[i], static_cast<std::uint8_t>(values.size())).second) values.push_back(*v[i]);
      if (values.size() > 255 && c.type == ColumnType::string) {
        values.pop_back();
        code.clear();
        for (std::size_t k = 0; k < values.size(); ++k) code.emplace(values[k], static_cast<std::uint8_t>(k));
        for (auto& x : v)
          if (x && !code.contains(*x)) x.reset();
      }
    }
    bool sequence = c.type == ColumnType::integer;  // every target's value its own place (index)
    for (std::size_t i = 0; i < n && sequence; ++i) sequence = v[i] && *v[i] == i;
    if (sequence) {
      col["type"] = "seq";
    } else if (!values.empty() && values.size() <= 255) {
      std::vector<std::uint8_t> d(n, 255);
      for (std::size_t i = 0; i < n; ++i)
        if (v[i]) d[i] = code.at(*v[i]);
      col["type"] = "dict8";
      col["values"] = values;
      col["data"] = base64_of(d);
    } else if (c.type == ColumnType::f32) {  // NaN (never a JSON number) = absent
      std::vector<float> d(n * c.width, std::numeric_limits<float>::quiet_NaN());
      for (std::size_t i = 0; i < n; ++i) {
        if (!v[i]) continue;
        if (c.width == 1)
          d[i] = static_cast<float>(v[i]->get<double>());
        else
          for (std::size_t k = 0; k < c.width; ++k) d[i * c.width + k] = static_cast<float>((*v[i])[k].get<double>());
      }
      col["type"] = c.width == 1 ? "f32" : fmt::format("f32x{}", c.width);
      col["data"] = base64_of(d);
    } else if (c.type == ColumnType::integer) {  // 16 bits when all fit (-32768 = absent), else 32 (INT32_MIN)
      std::vector<std::int32_t> d(n, std::numeric_limits<std::int32_t>::min());
      bool narrow = true;
      for (std::size_t i = 0; i < n; ++i)
        if (v[i]) {
          d[i] = static_cast<std::int32_t>(v[i]->get<std::int64_t>());
          narrow = narrow && d[i] > -32768 && d[i] <= 32767;
        }
      if (narrow) {
        std::vector<std::int16_t> d16(n, -32768);
        for (std::size_t i = 0; i < n; ++i)
          if (v[i]) d16[i] = static_cast<std::int16_t>(d[i]);
        col["type"] = "i16";
        col["data"] = base64_of(d16);
      } else {
        col["type"] = "i32";
        col["data"] = base64_of(d);
      }
    } else {  // booleans: 0 false, 1 true, 255 absent
      std::vector<std::uint8_t> d(n, 255);
      for (std::size_t i = 0; i < n; ++i)
        if (v[i]) d[i] = v[i]->get<bool>() ? 1 : 0;
      col["type"] = "bool8";
      col["data"] = base64_of(d);
    }
    for (std::size_t i = 0; i < n; ++i)
      if (v[i]) taken[i].push_back(c.key);
    columns.push_back(std::move(col));
  }
  // Whatever no column holds (keys the viewer does not know, values of another type), as JSON.
  nlohmann::json extra = nlohmann::json::array();
  for (std::size_t i = 0; i < n; ++i) {
    nlohmann::json rest = nlohmann::json::object();
    for (const auto& item : targets[i].items()) {
      const std::string& k = item.key();
      const nlohmann::json& val = item.value();
      const auto is = [&](const char* x) { return k == x; };  // (clang 14 cannot capture a structured binding)
      if (std::any_of(std::begin(kDroppedTargetKeys), std::end(kDroppedTargetKeys), is) ||
          std::any_of(taken[i].begin(), taken[i].end(), is))
        continue;
      rest[k] = val;
    }
    if (rest.empty()) continue;
    round_numbers(rest);
    extra.push_back({i, std::move(rest)});
  }
  nlohmann::json j = {{"n", n}, {"columns", std::move(columns)}};
  if (!extra.empty()) j["extra"] = std::move(extra);
  return j;
}

// Fills the shell's @NAME@ markers (found in the shell only, never in the inserted text).
std::string fill(std::string_view shell, const std::vector<std::pair<std::string, std::string>>& values) {
  std::string out;
  std::size_t at = 0;
  while (true) {
    const std::size_t a = shell.find("@CLEANPATH_", at);
    if (a == std::string_view::npos) break;
    const std::size_t b = shell.find('@', a + 1);
    if (b == std::string_view::npos) break;
    const std::string_view key = shell.substr(a + 1, b - a - 1);
    const auto it = std::find_if(values.begin(), values.end(), [&](const auto& kv) { return kv.first == key; });
    if (it == values.end()) {
      at = b;  // not a marker of ours: keep it
      continue;
    }
    out.append(shell.substr(at, a - at));
    out += it->second;
    at = b + 1;
  }
  out.append(shell.substr(at));
  return out;
}

}  // namespace

void ReportCloud::check(const std::string& what) const {
  const std::size_t n = size();
  auto one = [&](std::size_t m, const char* name) {
    if (m != 0 && m != n) fail(fmt::format("{}: {} has {} entries for {} points", what, name, m, n));
  };
  one(slice.size(), "slice");
  one(coverage.size(), "coverage");
  one(standoff_mm.size(), "standoff_mm");
  one(unfolded.size(), "unfolded");
}

std::vector<Eigen::Vector2f> unfolded_coords(const PointCloud& cloud, const Slices& slices) {
  if (slices.point_slice.size() != cloud.size())
    fail(fmt::format("report: {} slice labels for a cloud of {} points", slices.point_slice.size(), cloud.size()));
  const std::size_t G = slices.layers.size();
  std::vector<Eigen::Vector2f> uv(cloud.size());
  if (G == 0) {
    if (!cloud.empty()) fail("report: no layers to unfold");
    return uv;
  }
  std::vector<double> s0(G + 1, 0.0);  // meridian arc length at each layer's lower boundary
  for (std::size_t k = 0; k < G; ++k) s0[k + 1] = s0[k] + std::max(slices.layers[k].slant_mm, 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size(), 8192), [&](const auto& range) {
    for (std::size_t i = range.begin(); i < range.end(); ++i) {
      const auto& p = cloud.positions[i];
      const int k = layer_of(slices.layers, p.z());
      const Layer& L = slices.layers[static_cast<std::size_t>(k)];
      const double dz = L.z_max - L.z_min;
      const double t = dz > 0 ? std::clamp((p.z() - L.z_min) / dz, 0.0, 1.0) : 0.5;
      double a = std::atan2(double(p.y()), double(p.x()));
      if (a < 0) a += 2 * kPi;
      uv[i] = Eigen::Vector2f(static_cast<float>(a * 180.0 / kPi),
                              static_cast<float>(s0[static_cast<std::size_t>(k)] + t * L.slant_mm));
    }
  });
  return uv;
}

ReportCloud make_report_cloud(const PointCloud& part_cloud, const Slices& slices) {
  ReportCloud c;
  c.unfolded = unfolded_coords(part_cloud, slices);
  c.points = part_cloud.positions;
  c.slice.assign(slices.point_slice.begin(), slices.point_slice.end());
  return c;
}

ReportCloud subsample(const ReportCloud& cloud, std::size_t max_points) {
  cloud.check("report cloud");
  const std::size_t n = cloud.size();
  if (n <= max_points) return cloud;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> h(n);
  for (std::size_t i = 0; i < n; ++i) h[i] = {splitmix64(i), static_cast<std::uint32_t>(i)};
  if (max_points > 0)
    std::nth_element(h.begin(), h.begin() + static_cast<std::ptrdiff_t>(max_points - 1), h.end());
  std::vector<std::uint32_t> keep(max_points);
  for (std::size_t j = 0; j < max_points; ++j) keep[j] = h[j].second;
  std::sort(keep.begin(), keep.end());
  ReportCloud out;
  auto take = [&](const auto& src, auto& dst) {
    if (src.empty()) return;
    dst.reserve(max_points);
    for (const std::uint32_t i : keep) dst.push_back(src[i]);
  };
  take(cloud.points, out.points);
  take(cloud.slice, out.slice);
  take(cloud.coverage, out.coverage);
  take(cloud.standoff_mm, out.standoff_mm);
  take(cloud.unfolded, out.unfolded);
  return out;
}

void check_plan(const nlohmann::json& plan, const std::filesystem::path& file) {
  if (!plan.is_object()) fail(file, "plan is not a JSON object");
  if (plan.contains("format") && plan["format"] != "cleanpath-plan")
    fail(file, fmt::format("format {} is not \"cleanpath-plan\"", plan["format"].dump()), Location::at_key("format"));
  if (plan.contains("schema_version") && plan["schema_version"] != kPlanSchemaVersion)
    fail(file,
         fmt::format("schema_version {} is not {}, the version this cleanpath reads (written by another version? "
                     "plan the scan again)",
                     plan["schema_version"].dump(), kPlanSchemaVersion),
         Location::at_key("schema_version"));
  if (!plan.contains("targets") || !plan["targets"].is_array())
    fail(file, "no \"targets\" array", Location::at_key("targets"));
  const auto& T = plan["targets"];
  for (std::size_t i = 0; i < T.size(); ++i) {
    const auto& t = T[i];
    const auto key = [&](const char* k) { return Location::at_key(fmt::format("targets[{}].{}", i, k)); };
    if (!t.is_object()) fail(file, "target is not an object", Location::at_key(fmt::format("targets[{}]", i)));
    const bool part = t.contains("position_part");
    if (!is_vec3(part ? t["position_part"] : t.value("position", nlohmann::json())))
      fail(file, "target needs 3 finite numbers", key(part ? "position_part" : "position"));
    if (t.contains("tool_axis_part") && !is_vec3(t["tool_axis_part"]))
      fail(file, "tool axis needs 3 finite numbers", key("tool_axis_part"));
    if (t.contains("kind") && !t["kind"].is_string()) fail(file, "kind is not a string", key("kind"));
    if (t.contains("layer") && !t["layer"].is_number_integer()) fail(file, "layer is not an integer", key("layer"));
  }
  for (const char* k : {"metrics", "job", "frames", "axis"})
    if (plan.contains(k) && !plan[k].is_object()) fail(file, "not a JSON object", Location::at_key(k));
  for (const char* k : {"layers", "stages"})
    if (plan.contains(k) && !plan[k].is_array()) fail(file, "not a JSON array", Location::at_key(k));
  if (plan.contains("layers"))
    for (std::size_t i = 0; i < plan["layers"].size(); ++i) {
      const auto& L = plan["layers"][i];
      if (!L.is_object() || !L.value("index", nlohmann::json()).is_number_integer() ||
          (L.contains("slices") && !L["slices"].is_array()))
        fail(file, "layer needs an integer index and a slices array", Location::at_key(fmt::format("layers[{}]", i)));
    }
}

std::string report_html(const nlohmann::json& plan, const ReportCloud& cloud, const ReportOptions& options) {
  check_plan(plan);
  cloud.check("report cloud");
  const ReportCloud shown = subsample(cloud, options.max_points);
  const std::string title = options.title.empty() ? std::string("cleanpath report") : options.title;
  std::string bundle(detail::viewer_bundle());
  // The page's copy of the plan without its targets, which go as columns (the viewer puts them back).
  nlohmann::json shown_plan = nlohmann::json::object();
  for (const auto& [k, v] : plan.items())
    if (k != "targets") shown_plan[k] = v;
  return fill(detail::viewer_shell(), {{"CLEANPATH_TITLE", html_escape(title)},
                                       {"CLEANPATH_VERSION", CLEANPATH_VERSION},
                                       {"CLEANPATH_PLAN", script_json(shown_plan)},
                                       {"CLEANPATH_TARGETS", script_json(targets_block(plan["targets"]))},
                                       {"CLEANPATH_CLOUD", script_json(cloud_block(shown, cloud.size()))},
                                       {"CLEANPATH_BUNDLE", std::move(bundle)}});
}

void write_report_html(const std::filesystem::path& out, const nlohmann::json& plan, const ReportCloud& cloud,
                       const ReportOptions& options) {
  write_file_atomic(out, report_html(plan, cloud, options));
}

nlohmann::json read_plan(const std::filesystem::path& path) {
  const MappedFile f(path);
  nlohmann::json plan;
  try {
    plan = nlohmann::json::parse(f.view());
  } catch (const nlohmann::json::parse_error& e) {
    fail(path, fmt::format("not valid JSON ({})", e.what()), Location::byte(e.byte > 0 ? e.byte - 1 : 0));
  }
  check_plan(plan, path);
  return plan;
}

ReportFiles write_report(const std::filesystem::path& plan_path, const nlohmann::json& plan, const ReportCloud& cloud,
                         const ReportOptions& options) {
  const std::filesystem::path dir = plan_path.parent_path();
  ReportFiles files{dir / "report.html", dir / "preview.png", dir / kReportCloudFile};
  // The page and the preview made side by side (independent; each deterministic), and only then
  // is anything written. Both validate the plan and the cloud first, in the same order, so a bad
  // input gives the same one error whichever task throws it.
  std::string html;
  std::vector<std::uint8_t> png;
  tbb::parallel_invoke([&] { html = report_html(plan, cloud, options); }, [&] { png = preview_png(plan, cloud); });
  if (options.write_cloud)
    write_report_cloud(files.cloud, cloud);
  else
    files.cloud.clear();
  write_file_atomic(files.html, html);
  write_file_atomic(files.preview, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
  return files;
}

}  // namespace cleanpath::report
