// The console of `plan` and `demo` (issue 19): each stage's line reaches a pipe when the stage
// ends (not at exit), each count says what it counts, -q prints nothing, and the CLI is one CLI
// (--output everywhere, plan --axis, one way to print the default job).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <regex>
#include <string>

#include "../support/test_support.hpp"

namespace cleanpath {
namespace {
namespace fs = std::filesystem;

const std::string& scan_file() {
  static test::TempDir dir;
  static const std::string scan = [] {
    const std::string s = (dir / "scan.ply").string();
    EXPECT_EQ(test::run_cli({"-q", "synth", "radome", "-o", s, "--points", "150000", "--views", "4", "--noise", "0.3"})
                  .exit_code,
              0);
    return s;
  }();
  return scan;
}

TEST(Console, StageLinesReachAPipeAsTheStagesEnd) {
  test::TempDir dir;
  const fs::path fifo = dir / "stdout.fifo", outdir = dir / "plan";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // The read end first, without blocking (posix_spawn returns only once the child has opened its
  // end), then blocking reads: the child's stdout is this pipe (not a terminal).
  const int fd = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  const pid_t pid = test::spawn_cli({"plan", scan_file(), "-o", outdir.string(), "--set", "safety.min_coverage=0"}, fifo,
                                    dir / "stderr");
  ASSERT_GT(pid, 0);
  ASSERT_EQ(::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK), 0);
  std::string got;
  bool running_at_first_stage = false, plan_json_at_first_stage = true;
  char buf[4096];
  while (true) {
    const ssize_t k = ::read(fd, buf, sizeof buf);
    if (k <= 0) break;
    const bool had = got.find("\noutlier_removal ") != std::string::npos;
    got.append(buf, static_cast<std::size_t>(k));
    if (!had && got.find("\noutlier_removal ") != std::string::npos) {
      // The preprocessing's lines are here: the process is still at work (align, segment, plan,
      // verify and every output are still to come), and has written no plan.json yet.
      int status = 0;
      running_at_first_stage = ::waitpid(pid, &status, WNOHANG) == 0;
      plan_json_at_first_stage = fs::exists(outdir / "plan.json");
    }
  }
  ::close(fd);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << got;
  EXPECT_EQ(WEXITSTATUS(status), 0) << test::read_bytes(dir / "stderr");
  EXPECT_TRUE(running_at_first_stage) << "the first stage lines arrived only when the process ended:\n" << got;
  EXPECT_FALSE(plan_json_at_first_stage) << "the first stage lines arrived only after the outputs were written";
  // Every stage, in order, each count with what it counts, and the time.
  const char* rows[] = {"read", "voxel_grid", "outlier_removal", "align", "segment", "plan", "verify", "write"};
  std::size_t at = 0;
  for (const char* r : rows) {
    const std::size_t p = got.find(std::string("\n") + r + " ", at);
    ASSERT_NE(p, std::string::npos) << r << " after byte " << at << " in\n" << got;
    at = p + 1;
  }
  EXPECT_TRUE(std::regex_search(got, std::regex(R"(\nsegment +\d+ points +-> +\d+ slices +\d+\.\d\d s\n)"))) << got;
  EXPECT_TRUE(std::regex_search(got, std::regex(R"(\nplan +\d+ slices +-> +\d+ targets +\d+\.\d\d s\n)"))) << got;
  EXPECT_TRUE(std::regex_search(got, std::regex(R"(\nverify +\d+ targets +-> +\d+ violations +\d+\.\d\d s\n)"))) << got;
  EXPECT_TRUE(std::regex_search(got, std::regex(R"(^stage +in +out +time\n)"))) << "a heading first:\n" << got;
  EXPECT_EQ(got.find('\r'), std::string::npos) << "no progress bar on a pipe";
  EXPECT_EQ(got.find('\x1b'), std::string::npos) << "no terminal control on a pipe";
}

TEST(Console, QuietPrintsNothing) {
  test::TempDir dir;
  const auto r = test::run_cli({"-q", "plan", scan_file(), "-o", (dir / "plan").string(), "--set", "safety.min_coverage=0"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err, "");
}

TEST(Console, DemoStreamsItsStageLinesWithTheirUnits) {
  test::TempDir dir;
  const auto r = test::run_cli({"demo", "--output", (dir / "demo").string(), "--points", "20000", "--no-timestamp"});
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 3) << r.err;
  EXPECT_TRUE(std::regex_search(r.out, std::regex(R"(\nrobot +\d+ targets +-> +\d+ regions +\d+\.\d\d s\n)"))) << r.out;
  // summary.txt (--no-timestamp) holds the same rows without their times.
  const std::string summary = test::read_bytes(dir / "demo" / "summary.txt");
  EXPECT_TRUE(std::regex_search(summary, std::regex(R"(\nrobot +\d+ targets +-> +\d+ regions *\n)"))) << summary;
}

TEST(Cli, PlanAxisIsTheJobsAlignAxis) {
  test::TempDir dir;
  const auto a = test::run_cli({"-q", "plan", scan_file(), "-o", (dir / "a").string(), "--axis", "z", "--set",
                                "safety.min_coverage=0", "--no-timestamp"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto b = test::run_cli({"-q", "plan", scan_file(), "-o", (dir / "b").string(), "--set", "align.axis=z", "--set",
                                "safety.min_coverage=0", "--no-timestamp"});
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const auto ja = nlohmann::json::parse(test::read_bytes(dir / "a" / "plan.json"));
  EXPECT_EQ(ja["job"]["align.axis"], "z");
  EXPECT_EQ(test::read_bytes(dir / "a" / "plan.json"), test::read_bytes(dir / "b" / "plan.json"));
  // --set comes after --axis.
  const auto c = test::run_cli({"-q", "plan", scan_file(), "-o", (dir / "c").string(), "--axis", "x", "--set",
                                "align.axis=z", "--set", "safety.min_coverage=0", "--no-timestamp"});
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_EQ(test::read_bytes(dir / "c" / "plan.json"), test::read_bytes(dir / "b" / "plan.json"));
  const auto bad = test::run_cli({"plan", scan_file(), "-o", (dir / "d").string(), "--axis", "sideways"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(bad.err.rfind("cleanpath: error: --axis: ", 0), 0u) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "d" / "plan.json"));
}

TEST(Cli, OneLongNameForTheOutputOption) {
  // Every command with -o spells it --output (demo said --out).
  for (const char* cmd : {"plan", "demo", "synth", "report", "calibrate"}) {
    const auto r = test::run_cli({cmd, "--help"});
    EXPECT_NE(r.out.find("-o,--output"), std::string::npos) << cmd << ":\n" << r.out;
    EXPECT_EQ(r.out.find("--out "), std::string::npos) << cmd;
  }
}

TEST(Cli, OneWayToPrintTheDefaultJob) {
  const auto r = test::run_cli({"job", "--print-default"});
  ASSERT_EQ(r.exit_code, 0);
  const auto old = test::run_cli({"plan", "--print-default-job"});
  EXPECT_EQ(old.exit_code, 2);
  EXPECT_NE(old.err.find("cleanpath job --print-default"), std::string::npos) << old.err;
  EXPECT_EQ(old.out, "");
  EXPECT_EQ(test::run_cli({"plan", "--help"}).out.find("--print-default-job"), std::string::npos);
}

TEST(Cli, TheDefaultJobWarnsOfNothing) {
  // Table 1 values that fit together: 20 mJ x 50 kHz = the 1 kW source (50 mJ would be capped).
  test::TempDir dir;
  const auto r = test::run_cli({"plan", scan_file(), "-o", (dir / "p").string(), "--set", "safety.min_coverage=0",
                                "--no-timestamp"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(test::read_bytes(dir / "p" / "plan.json"));
  for (const auto& n : j["notes"]) EXPECT_EQ(n.get<std::string>().find("capped"), std::string::npos) << n;
  EXPECT_DOUBLE_EQ(j["process"]["pulse_mj"].get<double>(), 20.0);
}

TEST(Outputs, PlanJsonCompactByDefaultAndSurfacePlyOnlyWhenAsked) {
  test::TempDir dir;
  const auto a = test::run_cli({"-q", "plan", scan_file(), "-o", (dir / "a").string(), "--set", "safety.min_coverage=0",
                                "--no-timestamp"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto b = test::run_cli({"-q", "plan", scan_file(), "-o", (dir / "b").string(), "--set", "safety.min_coverage=0",
                                "--no-timestamp", "--set", "output.plan_json=full", "--set", "output.surface_ply=true"});
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const std::string compact = test::read_bytes(dir / "a" / "plan.json"), full = test::read_bytes(dir / "b" / "plan.json");
  EXPECT_EQ(std::count(compact.begin(), compact.end(), '\n'), 1) << "compact: one line";
  EXPECT_GT(std::count(full.begin(), full.end(), '\n'), 1000);
  auto ja = nlohmann::json::parse(compact), jb = nlohmann::json::parse(full);
  // The same values (the job block differs in the two keys set).
  EXPECT_EQ(ja["targets"], jb["targets"]);
  ja.erase("job"), jb.erase("job"), ja.erase("job_changed"), jb.erase("job_changed");
  EXPECT_EQ(ja, jb);
  EXPECT_FALSE(fs::exists(dir / "a" / "surface.ply"));
  EXPECT_TRUE(fs::exists(dir / "b" / "surface.ply"));
  // A rerun that no longer asks for surface.ply leaves none of the earlier run's.
  ASSERT_EQ(test::run_cli({"-q", "plan", scan_file(), "-o", (dir / "b").string(), "--set", "safety.min_coverage=0"}).exit_code,
            0);
  EXPECT_FALSE(fs::exists(dir / "b" / "surface.ply"));
}

TEST(Outputs, TheReportOfAMillionPointPlanIsAtMostFourMegabytes) {
  // Issue 19: report.html was 10-15 MB for a 1 M point scan. The page shows at most 90 000 points
  // (ReportOptions::max_points) and the targets' numbers the viewer shows.
  test::TempDir dir;
  const std::string scan = (dir / "scan.ply").string();
  ASSERT_EQ(test::run_cli({"-q", "synth", "radome", "-o", scan, "--points", "1000000", "--views", "4", "--noise", "0.3"})
                .exit_code,
            0);
  const auto r = test::run_cli({"-q", "plan", scan, "-o", (dir / "p").string(), "--set", "safety.min_coverage=0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto size = fs::file_size(dir / "p" / "report.html");
  EXPECT_LE(size, 4'000'000u);
  const std::string html = test::read_bytes(dir / "p" / "report.html");
  EXPECT_NE(html.find("\"n\":90000"), std::string::npos) << "the page shows its budget of the cloud's points";
}

}  // namespace
}  // namespace cleanpath
