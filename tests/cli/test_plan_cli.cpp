// `cleanpath plan` as a user runs it: synth a scan, plan it, read plan.json back.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "../support/test_support.hpp"

namespace cleanpath {
namespace {

TEST(PlanCli, WritesPlanJsonWithTheSchemaAndTrajectoryCsv) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "80000", "--views", "4", "--noise", "0.3",
                           "--pose", "random"})
                .exit_code,
            0);
  // (A 4-view scan of 80 k points covers 98 %: below the coverage gate, which has its own tests.)
  const auto r = test::run_cli({"plan", scan, "-o", (dir / "out").string(), "--set", "segment.h_mm=120", "--set",
                                "safety.min_coverage=0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("m2/h"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(test::read_bytes(dir / "out/plan.json"));
  EXPECT_EQ(j["units"], "mm");
  ASSERT_EQ(j["frames"]["scan_to_part"].size(), 16u);
  ASSERT_EQ(j["frames"]["part_to_robot"].size(), 16u);
  EXPECT_EQ(j["job"]["segment.h_mm"], 120);
  ASSERT_GT(j["layers"].size(), 3u);
  for (const auto& L : j["layers"])
    for (const auto& s : L["slices"]) {
      EXPECT_TRUE(s.contains("id") && s.contains("points") && s.contains("centroid") && s.contains("normal"));
      EXPECT_NEAR(std::hypot(double(s["normal"][0]), double(s["normal"][1]), double(s["normal"][2])), 1.0, 1e-9);
    }
  ASSERT_GT(j["targets"].size(), 100u);
  for (const auto& t : j["targets"]) {
    for (const char* k : {"position", "quaternion", "position_part", "tool_axis_part", "layer", "kind", "speed_mm_s", "laser"})
      ASSERT_TRUE(t.contains(k)) << k;
    const double w = t["quaternion"][0], x = t["quaternion"][1], y = t["quaternion"][2], z = t["quaternion"][3];
    EXPECT_NEAR(w * w + x * x + y * y + z * z, 1.0, 1e-12);
    EXPECT_GT(double(t["speed_mm_s"]), 0);
  }
  for (const char* k : {"surface_area_m2", "cycle_time_s", "efficiency_m2_per_h", "utilisation"})
    EXPECT_GT(double(j["metrics"][k]), 0) << k;
  const std::string csv = test::read_bytes(dir / "out/trajectory.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), static_cast<long>(j["targets"].size()) + 1);
}

TEST(PlanCli, PrintDefaultJobListsEveryKey) {
  const auto r = test::run_cli({"job", "--print-default"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* k : {"focal_mm", "normal_k", "transition_speed_factor", "chord_tol_mm", "rep_rate_khz", "h_mm"})
    EXPECT_NE(r.out.find(k), std::string::npos) << k;
}

TEST(PlanCli, BadValueIsOneLineExit2AndNothingWritten) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "20000"}).exit_code, 0);
  const auto r = test::run_cli({"plan", scan, "-o", (dir / "out").string(), "--set", "tool.focal_mm=0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("tool.focal_mm"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

// A calibration written with `calibrate --accept` although one pair was 30 mm off records its RMS;
// `plan` refuses it against safety.max_calibration_rms_mm (default 1 mm) before reading the scan.
TEST(PlanCli, ACalibrationOverTheRmsLimitIsRefused) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "20000"}).exit_code, 0);
  // Seven pairs on a 600 mm dome, robot = scan + (2200, 0, 25) mm, the fourth mistyped by 30 mm.
  std::string csv = "cloud_x,cloud_y,cloud_z,robot_x,robot_y,robot_z\n";
  for (int i = 0; i < 7; ++i) {
    const double az = 0.9 * i, el = 0.15 + 0.2 * i;
    const double x = 600 * std::cos(el) * std::cos(az), y = 600 * std::cos(el) * std::sin(az), z = 600 * std::sin(el);
    csv += fmt::format("{},{},{},{},{},{}\n", x, y, z, x + 2200 + (i == 3 ? 30 : 0), y, z + 25);
  }
  test::write_bytes(dir / "pairs.csv", csv);
  const std::string calib = (dir / "calib.yaml").string();
  ASSERT_EQ(test::run_cli({"calibrate", (dir / "pairs.csv").string(), "-o", calib}).exit_code, 2);
  const auto accepted = test::run_cli({"-q", "calibrate", (dir / "pairs.csv").string(), "-o", calib, "--accept"});
  ASSERT_EQ(accepted.exit_code, 0) << accepted.err;
  const auto rms = [&] {
    const std::string y = test::read_bytes(calib);
    return std::strtod(y.c_str() + y.find("rms_mm: ") + 8, nullptr);
  }();
  ASSERT_GT(rms, 1.0);

  const auto r = test::run_cli({"plan", scan, "-o", (dir / "out").string(), "--set", "robot.calibration=" + calib});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("cleanpath: error: " + calib + ": ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(fmt::format("RMS residual {:.4g} mm", rms)), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("safety.max_calibration_rms_mm = 1 mm"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  // Raising the limit above the recorded RMS lets the same job past the check (and only that).
  const auto raised = test::run_cli({"-q", "plan", scan, "-o", (dir / "out2").string(), "--set", "robot.calibration=" + calib,
                                     "--set", fmt::format("safety.max_calibration_rms_mm={}", 2 * rms)});
  EXPECT_NE(raised.exit_code, 2) << raised.err;
  EXPECT_EQ(raised.err.find("max_calibration_rms_mm"), std::string::npos) << raised.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "out2" / "plan.json"));
}

}  // namespace
}  // namespace cleanpath

namespace cleanpath {
namespace {
TEST(CompareLayeringCli, ThreeLayeringsSideBySide) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "60000", "--noise", "0.2"}).exit_code, 0);
  const auto r = test::run_cli({"compare-layering", scan, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 3u);
  EXPECT_EQ(j[0]["layering"], "paper");
  EXPECT_EQ(j[1]["layering"], "adaptive");
  EXPECT_EQ(j[2]["layering"], "focus");
  for (const auto& m : j) {
    EXPECT_GT(double(m["coverage_fraction"]), 0.5);
    EXPECT_LE(double(m["coverage_fraction"]), 1.0);
    EXPECT_GE(double(m["apex_coverage"]), 0.0);
    EXPECT_GT(double(m["cycle_time_s"]), 0);
    EXPECT_GT(double(m["laser_on_rate_m2_per_h"]), 0);
  }
  // What the focus layering buys on this sparse scan (60 k points, measured: coverage 97.4 % vs
  // 97.8 %, apex 98.7 % vs 96.3 %, overlap 3.3 % vs 7.7 %, laser-on 5.03 vs 4.82 m2/h): the apex,
  // less overlap and a faster laser-on rate at about the same coverage.
  EXPECT_GT(double(j[2]["apex_coverage"]), double(j[1]["apex_coverage"]));
  EXPECT_GE(double(j[2]["apex_coverage"]), 0.95);
  EXPECT_LT(double(j[2]["overlap_fraction"]), double(j[1]["overlap_fraction"]));
  EXPECT_GT(double(j[2]["laser_on_rate_m2_per_h"]), double(j[1]["laser_on_rate_m2_per_h"]));
  EXPECT_NEAR(double(j[2]["coverage_fraction"]), double(j[1]["coverage_fraction"]), 0.02);
}
}  // namespace
}  // namespace cleanpath

// All-or-nothing outputs, program headers and the verdict (issue 14): `plan` into a folder that
// already holds a run's outputs leaves that run's outputs only.
namespace cleanpath {
namespace {
namespace fs = std::filesystem;

/// The demo's scan and calibration (the sample cell, where the gate passes), made once per test.
struct Cell {
  test::TempDir t;
  fs::path scan, calib;
  // The demo's sample cell without running the demo (a whole plan, ~35 s under ASan): its scan
  // (the 1200 x 900 ogive, 4 stations, 0.3 mm noise, 1 % outliers, 2 holes) in the shape frame, and
  // the cell's part-to-robot transform as the calibration (the demo's is this one plus 0.04 mm).
  Cell() {
    fs::create_directories(t / "demo");
    scan = t / "demo/scan.ply";
    const auto r = test::run_cli({"-q", "synth", "radome", "-o", scan.string(), "--points", "60000", "--views", "4",
                                  "--noise", "0.3", "--outliers", "0.01", "--holes", "2", "--pose", "identity"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    calib = t / "demo/calib.yaml";
    test::write_bytes(calib, test::kSampleCellCalibration);
  }
  /// `plan SCAN -o OUT` in the sample cell with extra arguments.
  test::CliResult plan(const fs::path& scan_file, const fs::path& out, std::vector<std::string> extra = {}) const {
    std::vector<std::string> a = {"-q",    "plan",  scan_file.string(), "-o", out.string(), "--no-timestamp",
                                  "--set", "robot.calibration=" + calib.string(), "--set", "tool.mount_tilt_deg=30"};
    a.insert(a.end(), extra.begin(), extra.end());
    return test::run_cli(a);
  }
};

std::vector<std::string> files_in(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

nlohmann::json plan_json(const fs::path& out) { return nlohmann::json::parse(test::read_bytes(out / "plan.json")); }

TEST(PlanOutputs, ARefusedRerunLeavesNoProgramOfTheEarlierRunAndKeepsTheUsersFiles) {
  const Cell cell;
  const fs::path out = cell.t / "out";
  fs::create_directories(out);
  fs::copy_file(cell.scan, out / "scan.ply");  // plan OUT/scan.ply -o OUT: the scan stays
  test::write_bytes(out / "notes.txt", "the operator's notes");
  const std::string scan_bytes = test::read_bytes(out / "scan.ply");

  const auto first = cell.plan(out / "scan.ply", out, {"--set", "output.formats=[rapid, krl]"});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  ASSERT_FALSE(files_in(out / "rapid").empty());
  ASSERT_FALSE(files_in(out / "krl").empty());
  EXPECT_EQ(plan_json(out)["verdict"], "pass");
  EXPECT_EQ(plan_json(out)["programs"], nlohmann::json({"rapid", "krl"}));

  // The same plan, refused: a 1 mm workspace box far from the part.
  const auto second = cell.plan(out / "scan.ply", out, {"--set", "output.formats=[rapid, krl]", "--set",
                                                        "safety.workspace=[0, 0, 0, 1, 1, 1]"});
  EXPECT_EQ(second.exit_code, 3) << second.err;
  EXPECT_NE(second.err.find("no robot program written"), std::string::npos) << second.err;
  EXPECT_FALSE(fs::exists(out / "rapid")) << "the earlier run's RAPID program is still there";
  EXPECT_FALSE(fs::exists(out / "krl")) << "the earlier run's KRL program is still there";
  const auto j = plan_json(out);
  EXPECT_EQ(j["verdict"], "refused");
  EXPECT_EQ(j["programs"], nlohmann::json::array());
  EXPECT_FALSE(j["safety"]["ok"]);
  ASSERT_FALSE(j["safety"]["violations"].empty());
  const std::string name = j["safety"]["violations"][0]["target_name"];
  EXPECT_EQ(name.rfind("p", 0), 0u) << name;
  EXPECT_NE(second.err.find("target " + name + " workspace"), std::string::npos) << second.err;
  // The report shows this plan's verdict.
  EXPECT_NE(test::read_bytes(out / "report.html").find("\"verdict\":\"refused\""), std::string::npos);
  // The user's files are untouched; no temporary is left.
  EXPECT_EQ(test::read_bytes(out / "scan.ply"), scan_bytes);
  EXPECT_EQ(test::read_bytes(out / "notes.txt"), "the operator's notes");
  for (const std::string& f : files_in(out)) EXPECT_EQ(f.find(".tmp-"), std::string::npos) << f;
  EXPECT_EQ(files_in(out), (std::vector<std::string>{".cleanpath-outputs", "notes.txt", "plan.json", "preview.png",
                                                     "report.html", "scan.ply", "trajectory.csv"}));
}

TEST(PlanOutputs, ADialectOrModuleNoLongerProducedIsGone) {
  const Cell cell;
  const fs::path out = cell.t / "out", fresh = cell.t / "fresh";
  // First every dialect, on thin layers (more targets: a RAPID program split into more modules).
  const auto first = cell.plan(cell.scan, out, {"--set", "segment.h_mm=50"});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  for (const char* d : {"rapid", "krl", "urscript", "csv"}) ASSERT_TRUE(fs::is_directory(out / d)) << d;
  const auto modules_before = files_in(out / "rapid");
  // Then RAPID only, on the default layers.
  const std::vector<std::string> second_args = {"--set", "output.formats=[rapid]"};
  ASSERT_EQ(cell.plan(cell.scan, out, second_args).exit_code, 0);
  ASSERT_EQ(cell.plan(cell.scan, fresh, second_args).exit_code, 0);
  for (const char* d : {"krl", "urscript", "csv"}) EXPECT_FALSE(fs::exists(out / d)) << d << "/ is left from the first run";
  // The RAPID folder holds exactly what the second run writes, byte for byte.
  const auto modules = files_in(out / "rapid");
  EXPECT_EQ(modules, files_in(fresh / "rapid"));
  EXPECT_GT(modules_before.size(), modules.size()) << "the first run should write more modules (the test's premise)";
  for (const std::string& m : modules) EXPECT_EQ(test::read_bytes(out / "rapid" / m), test::read_bytes(fresh / "rapid" / m)) << m;
  EXPECT_EQ(files_in(out), files_in(fresh));
}

TEST(PlanOutputs, ProgramHeadersAndPlanJsonListTheJobKeysThatDiffer) {
  const Cell cell;
  const fs::path out = cell.t / "out";
  const fs::path job = cell.t / "job.yaml";
  test::write_bytes(job, "segment:\n  h_mm: 120\n");
  const auto r = cell.plan(cell.scan, out, {"-c", job.string(), "--set", "output.zone_mm=2", "--set",
                                            "output.formats=[rapid, krl]"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string mod;
  for (const std::string& f : files_in(out / "rapid")) mod += test::read_bytes(out / "rapid" / f);
  for (const std::string& line : {"! job file: " + job.string(), std::string("! job: segment.h_mm = 120"),
                                 std::string("! job: tool.mount_tilt_deg = 30"), std::string("! job: output.zone_mm = 2"),
                                 std::string("! job: output.formats = [rapid, krl]")})
    EXPECT_NE(mod.find(line), std::string::npos) << line;
  EXPECT_EQ(mod.find("job: defaults"), std::string::npos);
  std::string krl;
  for (const std::string& f : files_in(out / "krl")) krl += test::read_bytes(out / "krl" / f);
  EXPECT_NE(krl.find("job: segment.h_mm = 120"), std::string::npos);
  // plan.json: the same keys, in the job file's order.
  const auto j = plan_json(out);
  std::vector<std::string> keys;
  for (const auto& c : j["job_changed"]) keys.push_back(c["key"]);
  const std::vector<std::string> expected = {"segment.h_mm", "tool.mount_tilt_deg", "robot.calibration", "output.formats",
                                             "output.zone_mm"};
  EXPECT_EQ(keys, expected);
  EXPECT_EQ(j["job_changed"][0]["value"], 120);
  EXPECT_EQ(j["job_file"], job.string());
}

TEST(PlanOutputs, ForcedViolationsAreNamedAsTheProgramNamesTheirTargets) {
  const Cell cell;
  const fs::path out = cell.t / "out";
  // A workspace that cuts the apex off (robot z up to 1150 mm): ~1100 of ~7000 targets outside it.
  const auto r = cell.plan(cell.scan, out, {"--force", "--set", "safety.workspace=[-10000, -10000, -10000, 10000, 10000, 1150]"});
  // Exit 4, not 0: a script must not take a forced program for a passed one.
  ASSERT_EQ(r.exit_code, 4) << r.err;
  const auto j = plan_json(out);
  EXPECT_EQ(j["verdict"], "forced");
  // Every file of every dialect carries the mark (the RAPID secondary modules, KRL .dat and CSV too).
  std::size_t program_files = 0;
  for (const char* d : {"rapid", "krl", "urscript", "csv"})
    for (const std::string& f : files_in(out / d)) {
      ++program_files;
      EXPECT_NE(test::read_bytes(out / d / f).find("WARNING: FORCED past a failed safety gate"), std::string::npos)
          << d << "/" << f;
    }
  EXPECT_GE(program_files, 6u);  // rapid: main + modules, krl: .src + .dat, urscript, csv
  EXPECT_EQ(test::run_cli({"check-program", (out / "csv" / "cleanpath.csv").string()}).exit_code, 0);
  const auto& v = j["safety"]["violations"];
  ASSERT_GT(v.size(), 10u);
  std::string mod;
  for (const std::string& f : files_in(out / "rapid")) mod += test::read_bytes(out / "rapid" / f);
  // Violations across the plan: each name is declared in the
  // program at that target's place: same height and same distance from the part axis (the
  // program's work object is the part frame turned by the region's turn about the axis).
  // The header lists the first 50 (a module of thousands of comment lines would help nobody).
  for (std::size_t k = 0; k < v.size(); k += v.size() / 7) {
    const std::string name = v[k]["target_name"];
    const auto& t = j["targets"][std::size_t(v[k]["target"])];
    const std::string decl = "CONST robtarget " + name + " := [[";
    const auto at = mod.find(decl);
    ASSERT_NE(at, std::string::npos) << name;
    double x = 0, y = 0, z = 0;
    ASSERT_EQ(std::sscanf(mod.c_str() + at + decl.size(), "%lf,%lf,%lf", &x, &y, &z), 3) << name;
    const auto& p = t["position_part"];
    EXPECT_NEAR(z, double(p[2]), 0.01) << name;
    EXPECT_NEAR(std::hypot(x, y), std::hypot(double(p[0]), double(p[1])), 0.01) << name;
    if (k < 50) {
      EXPECT_NE(mod.find("! WARNING: target " + name + " workspace:"), std::string::npos) << name;
    }
  }
  EXPECT_NE(mod.find(fmt::format("! WARNING: ... {} more violations in plan.json", v.size() - 50)), std::string::npos);
  const std::string first_name = v[0]["target_name"];
  EXPECT_NE(r.err.find("target " + first_name + " workspace"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace cleanpath

namespace cleanpath {
namespace {
// A shop scan: the radome on a mounting ring on a table (synth --fixture), with outliers. `plan`
// removes the fixture below the rim, plans the part alone, passes, and says what it removed: the
// console line, a note, plan.json `base` and `stand` (issue 26).
TEST(FixtureCli, AScanOnAFixturePlansThePartAndReportsTheStand) {
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "60000", "--noise", "0.3", "--outliers", "0.01",
                           "--fixture", "60", "--pose", "random", "--seed", "3"})
                .exit_code,
            0);
  const auto r = test::run_cli({"plan", scan, "-o", (dir / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("base: the rim"), std::string::npos) << r.err;
  std::ifstream in(dir / "out" / "plan.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_TRUE(j["base"]["found"].get<bool>());
  EXPECT_GT(j["stand"]["removed_points"].get<std::size_t>() + j["stand"]["outer_skin_below_points"].get<std::size_t>(), 5000u);
  EXPECT_FALSE(j["removed"]["refused"].get<bool>());
  bool noted = false;
  for (const auto& n : j["notes"]) noted = noted || n.get<std::string>().rfind("base: ", 0) == 0;
  EXPECT_TRUE(noted);
  // A bad fixture height is one error line, exit 2.
  const auto bad = test::run_cli({"synth", "radome", "-o", (dir / "b.ply").string(), "--fixture", "-5"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--fixture"), std::string::npos) << bad.err;
}
}  // namespace
}  // namespace cleanpath
