// report.html, surface.ply, preview.png and `cleanpath report` (report/html.hpp, report/preview.hpp).
// The browser side is tests/report/browser_test.mjs (ctest report.browser).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <string>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/random.hpp"
#include "cleanpath/report/html.hpp"
#include "cleanpath/report/preview.hpp"
#include "cleanpath/segment/slices_io.hpp"
#include "report_fixture.hpp"
#include "support/test_support.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = 3.14159265358979323846;

const test::ReportFixture& fixture() {
  static const test::ReportFixture f = test::make_report_fixture(20000);
  return f;
}

std::vector<std::uint8_t> unbase64(const std::string& s) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::vector<std::uint8_t> out;
  std::uint32_t acc = 0;
  int bits = 0;
  for (const char c : s) {
    const int v = val(c);
    if (v < 0) break;  // '=' padding
    acc = (acc << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<std::uint8_t>((acc >> bits) & 0xff));
    }
  }
  return out;
}

template <typename T>
std::vector<T> decode(const nlohmann::json& j, const char* key) {
  const std::vector<std::uint8_t> b = unbase64(j.at(key).get<std::string>());
  EXPECT_EQ(b.size() % sizeof(T), 0u) << key;
  std::vector<T> v(b.size() / sizeof(T));
  std::memcpy(v.data(), b.data(), v.size() * sizeof(T));
  return v;
}

// The text of <script id="ID" ...>TEXT</script>.
std::string script_text(const std::string& html, const std::string& id) {
  const std::string open = "<script id=\"" + id + "\" type=\"application/json\">";
  const std::size_t a = html.find(open);
  EXPECT_NE(a, std::string::npos) << id;
  if (a == std::string::npos) return {};
  const std::size_t b = html.find("</script>", a);
  return html.substr(a + open.size(), b - a - open.size());
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

nlohmann::json minimal_plan() {
  nlohmann::json t1 = {{"position_part", {0, 0, 0}}};
  nlohmann::json t2 = {{"position_part", {10, 0, 0}}, {"kind", "clean"}};
  return {{"targets", {t1, t2}}};
}

constexpr const char* kUnshownTargetKeys[] = {"slice",     "fine",     "measured", "standoff_mm",
                                              "reachable", "roll_deg", "dwell_s",  "touch_up"};

/// The page's targets decoded from its targets block (the layout of viewer/src/data.js), written
/// here again from that description so that the test does not share the encoder's mistakes.
struct PageTargets {
  nlohmann::json targets = nlohmann::json::array();
  std::set<std::pair<std::size_t, std::string>> extra;  ///< (target, key) that came as JSON
};
PageTargets decode_targets(const nlohmann::json& block) {
  PageTargets out;
  const std::size_t n = block.at("n").get<std::size_t>();
  for (std::size_t i = 0; i < n; ++i) out.targets.push_back(nlohmann::json::object());
  std::set<std::string> keys;
  for (const auto& col : block.at("columns")) {
    const std::string key = col.at("key").get<std::string>(), type = col.at("type").get<std::string>();
    EXPECT_TRUE(keys.insert(key).second) << "two columns for " << key;
    const std::vector<std::uint8_t> b = unbase64(col.value("data", std::string()));
    auto values = [&]<typename T>(T, std::size_t width) {
      std::vector<T> v(n * width);
      EXPECT_EQ(b.size(), v.size() * sizeof(T)) << key;
      if (b.size() == v.size() * sizeof(T)) std::memcpy(v.data(), b.data(), b.size());
      return v;
    };
    if (type == "seq") {
      EXPECT_FALSE(col.contains("data")) << key;
      for (std::size_t i = 0; i < n; ++i) out.targets[i][key] = i;
    } else if (type.rfind("f32", 0) == 0) {
      const std::size_t w = type == "f32" ? 1 : std::stoul(type.substr(4));
      const auto v = values(float{}, w);
      for (std::size_t i = 0; i < n; ++i) {
        if (std::isnan(v[w * i])) continue;  // absent
        nlohmann::json x = nlohmann::json::array();
        for (std::size_t k = 0; k < w; ++k) x.push_back(double(v[w * i + k]));
        out.targets[i][key] = w == 1 ? x[0] : x;
      }
    } else if (type == "i16") {
      const auto v = values(std::int16_t{}, 1);
      for (std::size_t i = 0; i < n; ++i)
        if (v[i] != -32768) out.targets[i][key] = v[i];
    } else if (type == "i32") {
      const auto v = values(std::int32_t{}, 1);
      for (std::size_t i = 0; i < n; ++i)
        if (v[i] != std::numeric_limits<std::int32_t>::min()) out.targets[i][key] = v[i];
    } else if (type == "dict8") {
      const auto v = values(std::uint8_t{}, 1);
      const auto& names = col.at("values");
      for (std::size_t i = 0; i < n; ++i)
        if (v[i] != 255) out.targets[i][key] = names.at(v[i]);
    } else if (type == "bool8") {
      const auto v = values(std::uint8_t{}, 1);
      for (std::size_t i = 0; i < n; ++i) {
        EXPECT_TRUE(v[i] <= 1 || v[i] == 255) << key << "[" << i << "] = " << int(v[i]);
        if (v[i] != 255) out.targets[i][key] = v[i] == 1;
      }
    } else {
      ADD_FAILURE() << "column " << key << " of unknown type " << type;
    }
  }
  if (block.contains("extra"))
    for (const auto& e : block["extra"]) {
      const std::size_t i = e.at(0).get<std::size_t>();
      for (const auto& [k, v] : e.at(1).items()) {
        EXPECT_FALSE(out.targets.at(i).contains(k)) << "target " << i << " has " << k << " twice";
        out.targets[i][k] = v;
        out.extra.emplace(i, k);
      }
    }
  return out;
}

/// The page's plan (its plan block and its targets block) is the plan, less the target keys the
/// viewer does not show: every target has the same keys as in plan.json (a missing key stays
/// missing), the columns' numbers are the plan's rounded to float32 (exactly), the values that
/// came as JSON have their fractional numbers within 0.5e-4 (rounded to 1e-4).
void expect_page_plan(const std::string& html, const nlohmann::json& plan) {
  nlohmann::json page = nlohmann::json::parse(script_text(html, "cleanpath-plan"));
  EXPECT_FALSE(page.contains("targets")) << "the targets go as columns";
  const PageTargets T = decode_targets(nlohmann::json::parse(script_text(html, "cleanpath-targets")));
  nlohmann::json b = plan;
  ASSERT_TRUE(b.contains("targets"));
  ASSERT_EQ(T.targets.size(), b["targets"].size());
  for (std::size_t i = 0; i < T.targets.size(); ++i) {
    nlohmann::json& want = b["targets"][i];
    for (const char* k : kUnshownTargetKeys) want.erase(k);
    const nlohmann::json& got = T.targets[i];
    std::set<std::string> kw, kg;
    for (const auto& [k, v] : want.items()) kw.insert(k);
    for (const auto& [k, v] : got.items()) kg.insert(k);
    ASSERT_EQ(kg, kw) << "target " << i << "'s keys";
    for (const auto& [k, v] : want.items()) {
      const bool json = T.extra.contains({i, k});
      const nlohmann::json fw = nlohmann::json(v).flatten(), fg = nlohmann::json(got[k]).flatten();
      ASSERT_EQ(fg.size(), fw.size()) << "target " << i << " " << k;
      for (auto it = fw.begin(); it != fw.end(); ++it) {
        ASSERT_TRUE(fg.contains(it.key())) << "target " << i << " " << k << it.key();
        const nlohmann::json& x = fg[it.key()];
        if (it->is_number() && !json && it->is_number_float()) {
          // float32 of the plan's number, exactly (the viewer gets no less than that).
          ASSERT_EQ(x.get<double>(), double(static_cast<float>(it->get<double>()))) << "target " << i << " " << k << it.key();
        } else if (it->is_number_float()) {
          ASSERT_NEAR(x.get<double>(), it->get<double>(), 0.5e-4 + 1e-12) << "target " << i << " " << k << it.key();
        } else if (it->is_number()) {  // integers: exactly (an f32 column holds small ones exactly)
          ASSERT_EQ(x.get<double>(), it->get<double>()) << "target " << i << " " << k << it.key();
        } else {
          ASSERT_EQ(x, *it) << "target " << i << " " << k << it.key();
        }
      }
    }
  }
  page["targets"] = b["targets"];
  EXPECT_EQ(page, b);
}

TEST(ReportHtml, EmbedsThePlanAndTheCloudLosslesslyWithinTheQuantisation) {
  const auto& f = fixture();
  const std::string html = report::report_html(f.plan, f.cloud);
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  // Exactly the four closing tags of the page's own scripts: the job's "</script>" is escaped.
  EXPECT_EQ(count(html, "</script>"), 4u);
  EXPECT_EQ(count(html, "window.__injected"), 1u);  // inside the escaped JSON string only
  EXPECT_EQ(count(html, "http://") + count(html, "https://cdn"), count(html, "http://www.w3.org"))
      << "the page names no outside resource";

  expect_page_plan(html, f.plan);

  const nlohmann::json c = nlohmann::json::parse(script_text(html, "cleanpath-cloud"));
  const std::size_t n = f.cloud.size();
  ASSERT_EQ(c["n"].get<std::size_t>(), n);
  EXPECT_EQ(c["total"].get<std::size_t>(), n);
  const auto q = decode<std::uint16_t>(c, "positions");
  ASSERT_EQ(q.size(), 3 * n);
  Eigen::Vector3d lo, hi;
  for (int a = 0; a < 3; ++a) {
    lo[a] = c["bbox"]["min"][a].get<double>();
    hi[a] = c["bbox"]["max"][a].get<double>();
  }
  double worst = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      const double back = lo[a] + q[3 * i + std::size_t(a)] / 65535.0 * (hi[a] - lo[a]);
      worst = std::max(worst, std::abs(back - f.cloud.points[i][a]) / (hi[a] - lo[a]));
    }
  EXPECT_LE(worst, 0.5 / 65535 + 1e-6) << "16-bit quantisation: half a step of the extent at most";
  const auto slice = decode<std::uint16_t>(c, "slice16");
  EXPECT_TRUE(std::equal(slice.begin(), slice.end(), f.cloud.slice.begin()));
  const auto cov = decode<std::uint8_t>(c, "coverage");
  ASSERT_EQ(cov.size(), n);
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(cov[i], std::min(f.cloud.coverage[i], 255));
  const auto e = decode<std::int16_t>(c, "standoff_cmm");
  ASSERT_EQ(e.size(), n);
  for (std::size_t i = 0; i < n; ++i) ASSERT_NEAR(e[i] / 100.0, f.cloud.standoff_mm[i], 0.005 + 1e-6);
  const auto uv = decode<std::uint16_t>(c, "unfolded");
  ASSERT_EQ(uv.size(), 2 * n);
  for (int k = 0; k < 2; ++k) {
    const double a = c["unfolded_range"]["min"][k].get<double>(), b = c["unfolded_range"]["max"][k].get<double>();
    for (std::size_t i = 0; i < n; ++i)
      ASSERT_NEAR(a + uv[2 * i + std::size_t(k)] / 65535.0 * (b - a), f.cloud.unfolded[i][k], 0.5 * (b - a) / 65535 + 1e-4);
  }
  EXPECT_EQ(html, report::report_html(f.plan, f.cloud)) << "same input, same bytes";
}

// A calibrated plan the size of the demo's (9 954 targets): every key job/plan_json.cpp writes for a
// target, with robot poses and joints in a turntable cell — every 10th target unreachable (no
// joints, no roll), region 0's targets without table_deg (the table's home), a few with a dwell or
// a touch-up — and numbers with all their digits, as the planner writes them. As in the demo's
// plan, a speed per kind and a table angle per region.
nlohmann::json calibrated_plan(std::size_t n) {
  std::uint64_t state = 7;
  auto r = [&] { return double(splitmix64(state++) >> 11) * 0x1p-53; };  // [0, 1)
  nlohmann::json T = nlohmann::json::array();
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 2 * kPi * r();
    const Eigen::Vector3d axis = Eigen::Vector3d(r() - 0.5, r() - 0.5, r() - 0.5).normalized();
    const Eigen::Vector3d focus(600 * std::cos(a), 600 * std::sin(a), 1200 * r());
    const Eigen::Vector4d q = Eigen::Vector4d(r() - 0.5, r() - 0.5, r() - 0.5, r() - 0.5).normalized();
    const char* kind = i == 0 ? "approach" : i + 1 == n ? "retract" : i % 50 == 0 ? "transition" : "clean";
    const int region = static_cast<int>(i / 1500);
    nlohmann::json t = {{"index", i},
                        {"position", test::json3(focus + Eigen::Vector3d(1800, -200, 400))},
                        {"quaternion", {q[0], q[1], q[2], q[3]}},
                        {"position_part", test::json3(focus)},
                        {"tool_point_part", test::json3(focus - 250 * axis)},
                        {"tool_axis_part", test::json3(axis)},
                        {"layer", i / 500},
                        {"region", region},
                        {"slice", i / 40},
                        {"kind", kind},
                        {"speed_mm_s", std::string(kind) == "clean" ? 14.452381 : i + 1 == n ? 250.0 : 100.0},
                        {"laser", std::string(kind) == "clean"},
                        {"fine", r() < 0.2}};
    if (i % 97 == 0) t["dwell_s"] = 0.5;
    if (i % 113 == 0) t["touch_up"] = true;
    if (std::string(kind) == "clean") {
      t["measured"] = r() < 0.95;
      t["standoff_mm"] = 4 * r() - 2;
    }
    t["reachable"] = i % 10 != 3;
    if (i % 10 != 3) {
      nlohmann::json j = nlohmann::json::array();
      for (int k = 0; k < 6; ++k) j.push_back(360 * r() - 180);
      t["joints_deg"] = j;
      t["roll_deg"] = 20 * r() - 10;
    }
    if (region != 0) t["table_deg"] = 40.0 * region + 0.4172390625;
    T.push_back(t);
  }
  nlohmann::json plan = fixture().plan;  // layers, metrics, job, verdict, ...
  plan["targets"] = T;
  plan["robot"] = {{"model", "irb6700"}, {"calibrated", true}};
  return plan;
}

// A cloud of the page's budget of points (ReportOptions::max_points) with every per-point array.
report::ReportCloud budget_cloud(std::size_t n) {
  report::ReportCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    const auto h = [&](std::uint64_t k) { return double(splitmix64(4 * i + k) >> 11) * 0x1p-53; };
    const double a = 2 * kPi * h(0), z = 1200 * h(1);
    c.points.emplace_back(float(600 * std::cos(a)), float(600 * std::sin(a)), float(z));
    c.slice.push_back(static_cast<int>(h(2) * 276));
    c.coverage.push_back(static_cast<int>(h(3) * 6));
    c.standoff_mm.push_back(float(4 * h(2) - 2));
    c.unfolded.emplace_back(float(a * 180 / kPi), float(1.2 * z));
  }
  return c;
}

TEST(ReportHtml, ADemoSizedCalibratedReportIsAtMostFourMegabytesWithEveryTargetValue) {
  // Issue 19: the demo's report was 6.7 MB, ~4 MB of it the targets' JSON.
  const nlohmann::json plan = calibrated_plan(10000);
  const std::string html = report::report_html(plan, budget_cloud(report::ReportOptions{}.max_points));
  EXPECT_LE(html.size(), 3'800'000u);  // measured 3.69 MB (1.25 MB of it the targets)
  RecordProperty("report_bytes", std::to_string(html.size()));
  std::printf("report.html of %zu calibrated targets: %zu bytes (targets block %zu)\n", plan["targets"].size(),
              html.size(), script_text(html, "cleanpath-targets").size());
  expect_page_plan(html, plan);
  const PageTargets T = decode_targets(nlohmann::json::parse(script_text(html, "cleanpath-targets")));
  EXPECT_TRUE(T.extra.empty()) << "every value the planner writes has a column";
  // What expect_page_plan checks, on the two keys some targets lack.
  EXPECT_FALSE(T.targets[3].contains("joints_deg")) << "unreachable: no joints, not zeros";
  EXPECT_TRUE(T.targets[4].contains("joints_deg"));
  EXPECT_FALSE(T.targets[0].contains("table_deg")) << "region 0: no table angle, not 0 deg";
  EXPECT_TRUE(T.targets[1500].contains("table_deg"));
}

TEST(ReportHtml, TargetValuesNoColumnHoldsStayJson) {
  nlohmann::json plan = minimal_plan();
  nlohmann::json& t = plan["targets"];
  t[0]["region"] = "left";             // not an integer
  t[0]["laser"] = 1;                   // not a boolean
  t[0]["speed_mm_s"] = 1e300;          // past float32
  t[0]["joints_deg"] = {1.5, 2, 3};    // not 6 numbers
  t[0]["future_field"] = {{"a", 1.23456789}};
  t[1]["region"] = 3;
  t[1]["laser"] = false;
  t[1]["joints_deg"] = {1, 2, 3, 4, 5, 6.25};
  t[1]["index"] = 7;  // not its place: no "seq"
  report::ReportCloud cloud;
  cloud.points = {{0, 0, 0}};
  const std::string html = report::report_html(plan, cloud);
  expect_page_plan(html, plan);
  const nlohmann::json block = nlohmann::json::parse(script_text(html, "cleanpath-targets"));
  auto types = [](const nlohmann::json& b) {
    std::map<std::string, std::string> m;
    for (const auto& c : b["columns"]) m[c["key"].get<std::string>()] = c["type"].get<std::string>();
    return m;
  };
  EXPECT_EQ(types(block), (std::map<std::string, std::string>{{"index", "dict8"}, {"joints_deg", "f32x6"}, {"kind", "dict8"},
                                                               {"laser", "bool8"}, {"position_part", "f32x3"}, {"region", "dict8"}}))
      << "a column for each key some target has a value of its type, and none else";
  EXPECT_EQ(decode_targets(block).extra,
            (std::set<std::pair<std::size_t, std::string>>{
                {0, "future_field"}, {0, "joints_deg"}, {0, "laser"}, {0, "region"}, {0, "speed_mm_s"}}));

  // Past 255 different values: numbers as they are (16 bits, else 32), strings the first 255 coded
  // and the rest JSON.
  nlohmann::json many = {{"targets", nlohmann::json::array()}};
  for (int i = 0; i < 300; ++i)
    many["targets"].push_back({{"index", i},
                               {"position_part", {i, 0, 0}},
                               {"layer", 2 * i},
                               {"region", i % 2 ? 70000 + i : -i},
                               {"speed_mm_s", 10 + 0.1 * i},
                               {"kind", fmt::format("kind {}", i)}});
  const std::string h = report::report_html(many, cloud);
  expect_page_plan(h, many);
  const nlohmann::json mb = nlohmann::json::parse(script_text(h, "cleanpath-targets"));
  EXPECT_EQ(types(mb), (std::map<std::string, std::string>{{"index", "seq"}, {"kind", "dict8"}, {"layer", "i16"},
                                                            {"position_part", "f32x3"}, {"region", "i32"}, {"speed_mm_s", "f32"}}));
  EXPECT_EQ(decode_targets(mb).extra.size(), 300u - 255u);
}

TEST(ReportHtml, CapsTheBrowserCloudAndTellsTheTotal) {
  const auto& f = fixture();
  report::ReportOptions o;
  o.max_points = 5000;
  o.title = "R&D <radome>";
  const std::string html = report::report_html(f.plan, f.cloud, o);
  const nlohmann::json c = nlohmann::json::parse(script_text(html, "cleanpath-cloud"));
  EXPECT_EQ(c["n"].get<std::size_t>(), 5000u);
  EXPECT_EQ(c["total"].get<std::size_t>(), f.cloud.size());
  EXPECT_NE(html.find("<title>R&amp;D &lt;radome&gt;</title>"), std::string::npos);
}

TEST(ReportHtml, CopesWithMissingOptionalBlocks) {
  report::ReportCloud cloud;
  cloud.points = {{0, 0, 0}, {1, 2, 3}};
  const std::string html = report::report_html(minimal_plan(), cloud);
  const nlohmann::json c = nlohmann::json::parse(script_text(html, "cleanpath-cloud"));
  EXPECT_FALSE(c.contains("coverage"));
  EXPECT_FALSE(c.contains("standoff_cmm"));
  EXPECT_FALSE(c.contains("unfolded"));
  EXPECT_EQ(decode<std::uint16_t>(c, "slice16"), (std::vector<std::uint16_t>{65535, 65535}));  // none

  // Slice ids past 16 bits go as 32-bit integers.
  cloud.slice = {70000, -1};
  const nlohmann::json c32 = nlohmann::json::parse(script_text(report::report_html(minimal_plan(), cloud), "cleanpath-cloud"));
  EXPECT_EQ(decode<std::int32_t>(c32, "slice"), (std::vector<std::int32_t>{70000, -1}));
  EXPECT_NO_THROW(report::report_html(minimal_plan(), report::ReportCloud{}));  // path only
}

TEST(ReportHtml, RejectsABadPlanNamingTheKey) {
  const report::ReportCloud cloud;
  auto message = [&](const nlohmann::json& plan) {
    try {
      report::check_plan(plan, "job/plan.json");
    } catch (const Error& e) {
      EXPECT_EQ(e.file(), "job/plan.json");
      return e.location().key + ": " + e.message();
    }
    return std::string("no error");
  };
  EXPECT_EQ(message(nlohmann::json::array()), ": plan is not a JSON object");
  EXPECT_EQ(message({{"layers", nlohmann::json::array()}}), "targets: no \"targets\" array");
  nlohmann::json p = minimal_plan();
  p["targets"][1]["position_part"] = {1, 2};
  EXPECT_EQ(message(p), "targets[1].position_part: target needs 3 finite numbers");
  p = minimal_plan();
  p["targets"][0].erase("position_part");
  EXPECT_EQ(message(p), "targets[0].position: target needs 3 finite numbers");
  p = minimal_plan();
  p["targets"][0]["tool_axis_part"] = "up";
  EXPECT_EQ(message(p), "targets[0].tool_axis_part: tool axis needs 3 finite numbers");
  p = minimal_plan();
  p["metrics"] = 3;
  EXPECT_EQ(message(p), "metrics: not a JSON object");
  p = minimal_plan();
  p["layers"] = {{{"slices", nlohmann::json::array()}}};
  EXPECT_EQ(message(p), "layers[0]: layer needs an integer index and a slices array");
  p = minimal_plan();
  p["robot"] = {{"anything", 1}};  // unknown blocks are ignored
  p["targets"][0]["future_field"] = true;
  EXPECT_EQ(message(p), "no error");

  report::ReportCloud bad;
  bad.points = {{0, 0, 0}, {1, 1, 1}};
  bad.coverage = {1};
  EXPECT_THROW(report::report_html(minimal_plan(), bad), Error);
}

TEST(ReportHtml, ReadPlanNamesTheFileAndTheByte) {
  test::TempDir dir;
  test::write_bytes(dir / "plan.json", "{\"targets\": [1, 2,]}");
  try {
    report::read_plan(dir / "plan.json");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), (dir / "plan.json").string());
    EXPECT_EQ(e.location().kind, Location::Kind::byte);
    EXPECT_EQ(e.location().value, 18u);  // the ']' after the trailing comma
  }
  EXPECT_THROW(report::read_plan(dir / "missing.json"), Error);
}

TEST(Subsample, KeepsTheCapInOrderDeterministicallyAndUniformly) {
  report::ReportCloud c;
  const std::size_t n = 100000;
  for (std::size_t i = 0; i < n; ++i) {
    c.points.emplace_back(float(i), 0.0f, float(i % 1000));  // x encodes the index
    c.slice.push_back(int(i % 97));
    c.coverage.push_back(int(i % 5));
    c.standoff_mm.push_back(float(i) * 0.5f);
    c.unfolded.emplace_back(float(i), -float(i));
  }
  const report::ReportCloud s = report::subsample(c, 30000);
  ASSERT_EQ(s.size(), 30000u);
  s.check("subsample");
  std::vector<int> band(10, 0);
  for (std::size_t j = 0; j < s.size(); ++j) {
    const auto i = static_cast<std::size_t>(s.points[j].x());
    if (j > 0) {
      ASSERT_GT(s.points[j].x(), s.points[j - 1].x()) << "original order";
    }
    ASSERT_EQ(s.slice[j], int(i % 97));
    ASSERT_EQ(s.coverage[j], int(i % 5));
    ASSERT_EQ(s.standoff_mm[j], float(i) * 0.5f);
    ASSERT_EQ(s.unfolded[j].y(), -float(i));
    band[i / 10000]++;
  }
  // A uniform 30 % pick of each block of 10 000: 3 000 each, binomial sigma 46; allow 5 sigma.
  for (const int b : band) EXPECT_NEAR(b, 3000, 230);
  EXPECT_EQ(report::subsample(c, 30000).points, s.points);
  EXPECT_EQ(report::subsample(c, n).size(), n);
  EXPECT_EQ(report::subsample(c, 2 * n).size(), n);
}

TEST(ReportCloudFile, RoundTripsExactlyAndKeepsMissingArraysMissing) {
  test::TempDir dir;
  const auto& f = fixture();
  report::write_report_cloud(dir / "surface.ply", f.cloud);
  const report::ReportCloud back = report::read_report_cloud(dir / "surface.ply");
  EXPECT_EQ(back.points, f.cloud.points);
  EXPECT_EQ(back.slice, f.cloud.slice);
  EXPECT_EQ(back.coverage, f.cloud.coverage);
  EXPECT_EQ(back.standoff_mm, f.cloud.standoff_mm);
  EXPECT_EQ(back.unfolded, f.cloud.unfolded);

  report::ReportCloud only;
  only.points = {{1, 2, 3}, {4, 5, 6}};
  only.slice = {0, 7};
  report::write_report_cloud(dir / "only.ply", only);
  const report::ReportCloud o = report::read_report_cloud(dir / "only.ply");
  EXPECT_EQ(o.points, only.points);
  EXPECT_EQ(o.slice, only.slice);
  EXPECT_TRUE(o.coverage.empty() && o.standoff_mm.empty() && o.unfolded.empty());
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"only.ply", "surface.ply"})) << "no temporary left";
}

TEST(ReportCloudFile, BadFilesGiveOneClearError) {
  test::TempDir dir;
  report::ReportCloud c;
  c.points = {{1, 2, 3}, {4, 5, 6}};
  report::write_report_cloud(dir / "c.ply", c);
  std::string bytes = test::read_bytes(dir / "c.ply");
  test::write_bytes(dir / "short.ply", bytes.substr(0, bytes.size() - 5));
  try {
    report::read_report_cloud(dir / "short.ply");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), (dir / "short.ply").string());
    EXPECT_NE(e.message().find("truncated"), std::string::npos) << e.message();
  }
  test::write_bytes(dir / "ascii.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                                       "property float z\nend_header\n1 2 3\n");
  EXPECT_THROW(report::read_report_cloud(dir / "ascii.ply"), Error);
  test::write_bytes(dir / "noz.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\n"
                                     "property float y\nend_header\n");
  EXPECT_THROW(report::read_report_cloud(dir / "noz.ply"), Error);
}

// The unfolded coordinates against the true ogive: u is the azimuth; v is the meridian arc length
// from the base, which the layers' measured slant lengths approximate.
TEST(Unfolded, MatchesTheTrueAzimuthAndMeridianArc) {
  const auto& f = fixture();
  const RadomeShape& shape = f.shape;
  // True arc length s(z) from a fine polyline of the profile.
  const int N = 200000;
  std::vector<double> s(N + 1, 0.0);
  for (int i = 1; i <= N; ++i) {
    const double z0 = shape.length_mm * (i - 1) / N, z1 = shape.length_mm * i / N;
    s[std::size_t(i)] = s[std::size_t(i - 1)] + std::hypot(z1 - z0, shape.radius_at(z1) - shape.radius_at(z0));
  }
  const double S = s[N];
  double worst_u = 0, worst_v = 0;
  for (std::size_t i = 0; i < f.cloud.size(); ++i) {
    const auto& p = f.cloud.points[i];
    double a = std::atan2(double(p.y()), double(p.x())) * 180 / kPi;
    if (a < 0) a += 360;
    worst_u = std::max(worst_u, std::abs(a - f.cloud.unfolded[i].x()));
    const double t = std::clamp(double(p.z()) / shape.length_mm, 0.0, 1.0) * N;
    const double truth = s[std::size_t(std::floor(t))];
    worst_v = std::max(worst_v, std::abs(truth - f.cloud.unfolded[i].y()));
  }
  EXPECT_LT(worst_u, 1e-3);
  // Linear in z within a layer while the true arc is not: the chord-versus-arc error of a band
  // about 100 mm long on the ogive, plus the measured profile's error: 2 % of S.
  EXPECT_LT(worst_v, 0.02 * S) << "S = " << S << " mm";
}

// Preview: a sphere of radius R about c; slice 1 marks the +x cap, slice 2 the +y cap.
struct SphereJob {
  nlohmann::json plan;
  report::ReportCloud cloud;
  Eigen::Vector3d c{100, -50, 300};
  double R = 300;
};
SphereJob sphere_job() {
  SphereJob J;
  const int n = 40000;
  for (int i = 0; i < n; ++i) {  // Fibonacci sphere: evenly spread
    const double z = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - z * z), phi = i * 2.399963229728653;
    const Eigen::Vector3d d(r * std::cos(phi), r * std::sin(phi), z);
    J.cloud.points.push_back((J.c + J.R * d).cast<float>());
    J.cloud.slice.push_back(d.x() > 0.8 ? 1 : d.y() > 0.8 ? 2 : 0);
  }
  nlohmann::json a = {{"position_part", {J.c.x(), J.c.y(), J.c.z()}}, {"kind", "clean"}};
  nlohmann::json b = {{"position_part", {J.c.x() + 1, J.c.y(), J.c.z()}}, {"kind", "clean"}};
  J.plan = {{"targets", {a, b}}};
  return J;
}

// The factor k when `px` is slice colour `c` darkened by the preview's depth shading (k from 0.55
// for the farthest to 1 for the nearest points, channels rounded down), else 0.
double shade_of(const std::array<std::uint8_t, 3>& px, const Rgb& c) {
  const double cc = double(c.r) * c.r + double(c.g) * c.g + double(c.b) * c.b;
  const double k = (px[0] * double(c.r) + px[1] * double(c.g) + px[2] * double(c.b)) / cc;
  if (k < 0.5 || k > 1.01) return 0;
  const bool same = std::abs(px[0] - k * c.r) < 1.5 && std::abs(px[1] - k * c.g) < 1.5 && std::abs(px[2] - k * c.b) < 1.5;
  return same ? k : 0;
}

TEST(Preview, ThreeOrthographicViewsAtOneScale) {
  const SphereJob J = sphere_job();
  report::PreviewOptions o;
  o.view_px = 300;
  const report::PreviewLayout L = report::preview_layout(J.plan, J.cloud, o);
  EXPECT_NEAR(L.mm_to_px, (300 - 2 * 14.0) / (2 * J.R), 0.01);  // the sphere fills the view, 14 px pad
  const report::PreviewImage img = report::render_preview(J.plan, J.cloud, o);
  ASSERT_EQ(img.width, L.width);
  ASSERT_EQ(img.height, L.height);
  const Rgb c1 = slice_color(1), c2 = slice_color(2);
  for (int v = 0; v < 3; ++v) {
    const Eigen::Vector2d ctr = L.pixel(v, J.c);
    const int ox = L.margin_px + v * (L.view_px + L.margin_px), oy = L.title_px;
    const auto panel = img.at(ox + L.view_px - 4, oy + L.view_px - 4);  // an empty corner
    double rmax = 0;
    std::pair<int, int> worst_px{0, 0};
    double left = 1e9, right = -1e9, top = 1e9, bottom = -1e9;
    Eigen::Vector2d sum1(0, 0), sum2(0, 0);
    int n1 = 0, n2 = 0;
    double k1 = 0, k2 = 0;
    for (int y = oy + 24; y < oy + L.view_px - 1; ++y)  // below the view's label
      for (int x = ox + 1; x < ox + L.view_px - 1; ++x) {
        const auto px = img.at(x, y);
        if (px == panel) continue;
        const double r = std::hypot(x + 0.5 - ctr.x(), y + 0.5 - ctr.y());
        if (r > rmax) worst_px = {x, y};
        rmax = std::max(rmax, r);
        left = std::min(left, x + 0.5);
        right = std::max(right, x + 0.5);
        top = std::min(top, y + 0.5);
        bottom = std::max(bottom, y + 0.5);
        if (const double k = shade_of(px, c1); k > 0) sum1 += Eigen::Vector2d(x, y), k1 += k, ++n1;
        if (const double k = shade_of(px, c2); k > 0) sum2 += Eigen::Vector2d(x, y), k2 += k, ++n2;
      }
    const double Rpx = J.R * L.mm_to_px;
    EXPECT_LE(rmax, Rpx + 2.5) << "view " << v << ": every point inside the projected disc; worst at "
                               << worst_px.first - ox << ", " << worst_px.second - oy;
    EXPECT_NEAR(right - ctr.x(), Rpx, 3) << "view " << v;
    EXPECT_NEAR(ctr.x() - left, Rpx, 3) << "view " << v;
    EXPECT_NEAR(bottom - ctr.y(), Rpx, 3) << "view " << v;
    EXPECT_LE(top, oy + 24.5) << "view " << v << ": up to the view's label";
    // Orientation: +x is right in the front and top views and faces the side view's viewer; +y is
    // right in the side view, up in the top view, and away from the front view's viewer.
    if (v == 0) {
      ASSERT_GT(n1, 0);
      EXPECT_GT(sum1.x() / n1 - ctr.x(), 0.8 * Rpx);
      // The +y cap is at the back of the front view (seen through gaps, darkest); it faces the side view.
      ASSERT_GT(n2, 0);
      EXPECT_LT(k2 / n2, 0.65);
    } else if (v == 1) {
      ASSERT_GT(n2, 0);
      EXPECT_GT(sum2.x() / n2 - ctr.x(), 0.8 * Rpx);
      EXPECT_GT(k2 / n2, 0.75);
      ASSERT_GT(n1, 0);
      EXPECT_GT(k1 / n1, 0.9) << "the +x cap is nearest to the side view's viewer";
      EXPECT_NEAR(sum1.x() / n1, ctr.x(), 0.2 * Rpx) << "the +x cap faces the side view";
    } else {
      ASSERT_GT(n1, 0);
      ASSERT_GT(n2, 0);
      EXPECT_GT(sum1.x() / n1 - ctr.x(), 0.8 * Rpx);
      EXPECT_GT(ctr.y() - sum2.y() / n2, 0.8 * Rpx);
    }
  }
  const auto png = report::preview_png(J.plan, J.cloud, o);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png[1], 'P');
  EXPECT_EQ(png, report::preview_png(J.plan, J.cloud, o)) << "same input, same bytes";
}

TEST(WriteReport, ThePlannersCallWritesAllThreeBesideThePlan) {
  test::TempDir dir;
  const auto& f = fixture();
  test::write_bytes(dir / "plan.json", f.plan.dump());
  const report::ReportFiles files = report::write_report(dir / "plan.json", f.plan, f.cloud);
  EXPECT_EQ(files.html, dir / "report.html");
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"plan.json", "preview.png", "report.html", "surface.ply"}));
  EXPECT_EQ(report::read_report_cloud(files.cloud).points, f.cloud.points);
  EXPECT_EQ(test::read_bytes(files.html), report::report_html(f.plan, f.cloud));
}

TEST(ReportCli, RebuildsTheReportFromPlanAndSurface) {
  test::TempDir dir;
  const auto& f = fixture();
  test::write_bytes(dir / "plan.json", f.plan.dump(1));
  report::write_report_cloud(dir / "surface.ply", f.cloud);
  const auto r = test::run_cli({"report", (dir / "plan.json").string(), "-o", (dir / "out" / "r.html").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = test::read_bytes(dir / "out" / "r.html");
  const nlohmann::json c = nlohmann::json::parse(script_text(html, "cleanpath-cloud"));
  EXPECT_EQ(c["n"].get<std::size_t>(), f.cloud.size());
  expect_page_plan(html, f.plan);
  EXPECT_GT(test::read_bytes(dir / "out" / "preview.png").size(), 1000u);

  // Without surface.ply: the path only, with a warning.
  test::TempDir bare;
  test::write_bytes(bare / "plan.json", minimal_plan().dump());
  const auto w = test::run_cli({"report", (bare / "plan.json").string(), "--no-preview"});
  EXPECT_EQ(w.exit_code, 0) << w.err;
  EXPECT_NE(w.err.find("surface.ply"), std::string::npos) << w.err;
  EXPECT_EQ(bare.entries(), (std::vector<std::string>{"plan.json", "report.html"}));
}

TEST(ReportCli, BadInputIsOneLineAndExitCodeTwo) {
  test::TempDir dir;
  test::write_bytes(dir / "plan.json", "{\"targets\": 5}");
  const auto r = test::run_cli({"report", (dir / "plan.json").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("plan.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("targets"), std::string::npos) << r.err;
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"plan.json"})) << "nothing half-written";

  test::write_bytes(dir / "plan.json", minimal_plan().dump());
  const auto m = test::run_cli({"report", (dir / "plan.json").string(), "--cloud", (dir / "nope.ply").string()});
  EXPECT_EQ(m.exit_code, 2);
  EXPECT_NE(m.err.find("nope.ply"), std::string::npos) << m.err;
}

}  // namespace
}  // namespace cleanpath
