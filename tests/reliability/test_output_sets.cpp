// Half-sets of outputs (issue 15, class 2): a folder's outputs are one transaction. A write error
// (disk full) anywhere leaves the previous set whole; a file where a program folder goes is refused
// before any work; SIGTERM at any point of a run leaves the old set or the new one; a second
// concurrent run into the same folder is refused (the folder is locked).
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "support/test_support.hpp"

namespace cleanpath::test {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

/// Every file under `dir` (relative path -> bytes), links and folders included by name.
std::map<std::string, std::string> tree(const fs::path& dir) {
  std::map<std::string, std::string> m;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const std::string rel = it->path().lexically_relative(dir).generic_string();
    if (it->is_directory()) m[rel + "/"] = "";
    else m[rel] = read_bytes(it->path());
  }
  return m;
}

std::vector<std::string> names(const std::map<std::string, std::string>& t) {
  std::vector<std::string> n;
  for (const auto& [k, v] : t) n.push_back(k);
  return n;
}

/// The entries that differ between two trees, by name (gtest would print megabytes of bytes).
std::string differences(const std::map<std::string, std::string>& a, const std::map<std::string, std::string>& b) {
  std::string d;
  for (const auto& [k, v] : a)
    if (!b.count(k)) d += "only before: " + k + "\n";
    else if (b.at(k) != v) d += "changed: " + k + "\n";
  for (const auto& [k, v] : b)
    if (!a.count(k)) d += "only after: " + k + "\n";
  return d;
}

/// A run's outputs without the bytes that vary from run to run (demo's summary.txt has timings).
std::map<std::string, std::string> stable(std::map<std::string, std::string> t) {
  if (t.count("summary.txt")) t["summary.txt"] = "(timings)";
  return t;
}

int wait_code(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::vector<std::string> demo_args(const fs::path& dir, int seed) {
  return {"-q", "demo", "-o", dir.string(), "--points", "8000", "--seed", std::to_string(seed), "--no-timestamp"};
}

/// The sample cell's scan and calibration (as tests/cli/test_plan_cli.cpp), for `plan` runs.
struct Cell {
  TempDir t;
  fs::path scan, calib;
  Cell() {
    scan = t / "scan.ply";
    const auto r = run_cli({"-q", "synth", "radome", "-o", scan.string(), "--points", "20000", "--views", "4", "--noise",
                            "0.3", "--pose", "identity"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    calib = t / "calib.yaml";
    write_bytes(calib, kSampleCellCalibration);
  }
  std::vector<std::string> plan_args(const fs::path& out, bool quiet = true) const {
    std::vector<std::string> a = {"plan", scan.string(), "-o", out.string(), "--no-timestamp",
                                  "--set", "robot.calibration=" + calib.string(), "--set", "tool.mount_tilt_deg=30",
                                  // A 4-view scan of 60 k points: 95 % coverage, below the coverage gate; these
                                  // tests are about the outputs (the gate has its own tests).
                                  "--set", "safety.min_coverage=0"};
    if (quiet) a.insert(a.begin(), "-q");
    return a;
  }
};

// Before: the demo wrote its files one by one, so a write error after scan.ply (here: a file size
// limit, as a full disk fails a write) left the new scan and stage outputs beside the old plan.
TEST(OutputSets, AWriteErrorLeavesThePreviousSetWhole) {
  TempDir t;
  const fs::path dir = t / "demo";
  const CliResult first = run_cli(demo_args(dir, 1));
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const auto before = tree(dir);
  ASSERT_TRUE(before.count("rapid/"));
  // The limit lets the scan be written (the first output) and fails a later, larger one (the report).
  const auto scan_size = static_cast<rlim_t>(fs::file_size(dir / "scan.ply"));
  const auto report_size = static_cast<rlim_t>(fs::file_size(dir / "report.html"));
  ASSERT_GT(report_size, scan_size * 2);
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);  // inherited: write() fails with EFBIG
  rlimit lim = old;
  lim.rlim_cur = scan_size * 3 / 2;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &lim), 0);
  const pid_t pid = spawn_cli(demo_args(dir, 2), {}, t / "err");
  ::setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  ASSERT_GT(pid, 0);
  EXPECT_EQ(wait_code(pid), 2);
  const std::string err = read_bytes(t / "err");
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_NE(err.find("cannot write"), std::string::npos) << err;
  EXPECT_EQ(differences(before, tree(dir)), "") << "the previous set changed";
}

// Before: a file named rapid (not written by cleanpath) was found only after the whole run, at commit.
TEST(OutputSets, AFileWhereAProgramFolderGoesIsRefusedBeforeWork) {
  Cell cell;
  const fs::path out = cell.t / "out";
  fs::create_directories(out);
  write_bytes(out / "rapid", "the user's notes");
  const CliResult r = run_cli(cell.plan_args(out, false));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(out.string() + "/rapid: is a file that cleanpath did not write"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << "the plan ran before the refusal:\n" << r.out;
  EXPECT_EQ(tree(out), (std::map<std::string, std::string>{{"rapid", "the user's notes"}}));
}

/// True while some process holds a flock on `p` (from /proc/locks; read only, no lock taken).
bool locked(const fs::path& p) {
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return false;
  std::ifstream f("/proc/locks");
  const std::string ino = ":" + std::to_string(st.st_ino) + " ";
  for (std::string line; std::getline(f, line);)
    if (line.find("FLOCK") != std::string::npos && line.find(ino) != std::string::npos) return true;
  return false;
}

// Before: both runs wrote, each its own set; with per-file writes plan.json of one beside the
// programs of the other. Now the first run holds the folder and the second is refused at once.
TEST(OutputSets, ASecondConcurrentRunIntoTheSameFolderIsRefused) {
  Cell cell;
  const fs::path out = cell.t / "out";
  fs::create_directories(out);
  const pid_t first = spawn_cli(cell.plan_args(out), {}, cell.t / "err1");
  ASSERT_GT(first, 0);
  bool seen = false;
  int status = 0;
  bool ended = false;
  for (const auto deadline = Clock::now() + std::chrono::seconds(60); !seen && Clock::now() < deadline;) {
    seen = locked(out);
    if (!seen && ::waitpid(first, &status, WNOHANG) == first) {
      ended = true;
      break;
    }
    if (!seen) std::this_thread::sleep_for(std::chrono::microseconds(300));
  }
  ASSERT_TRUE(seen) << "the first run never locked " << out << (ended ? " (it ended)" : "");
  const CliResult second = run_cli(cell.plan_args(out));
  EXPECT_EQ(second.exit_code, 2) << second.err;
  EXPECT_EQ(second.err, "cleanpath: error: " + out.string() + ": is in use by another cleanpath run (pid " +
                            std::to_string(first) + "): wait for it to end or choose another output folder\n");
  EXPECT_EQ(wait_code(first), 0) << read_bytes(cell.t / "err1");
  const auto after = tree(out);
  EXPECT_TRUE(after.count("plan.json") && after.count("rapid/")) << testing::PrintToString(names(after));
  EXPECT_FALSE(locked(out)) << "the lock outlived the run";
}

// Before: SIGTERM after the demo had written scan.ply (or any of its files) left the new scan
// beside the old plan and programs, while printing "no output was left half-written". Now the
// folder holds the old set or the new one, whenever the signal comes.
TEST(OutputSets, DemoInterruptedAtAnyPointLeavesTheOldSetOrTheNewOne) {
  TempDir t;
  const fs::path a = t / "a", b = t / "b", dir = t / "demo";
  const auto t0 = Clock::now();
  ASSERT_EQ(run_cli(demo_args(a, 1)).exit_code, 0);
  const auto run_time = Clock::now() - t0;
  ASSERT_EQ(run_cli(demo_args(b, 2)).exit_code, 0);
  const auto old_set = stable(tree(a)), new_set = stable(tree(b));
  ASSERT_TRUE(old_set != new_set);
  // (The two sets may name different files: seed 2 needs one RAPID module more. The folder must
  // then hold exactly one of them, extra module and all, or none of it.)
  int saw_old = 0, saw_new = 0;
  for (const double at : {0.4, 0.8}) {
    SCOPED_TRACE(at);
    fs::remove_all(dir);
    fs::copy(a, dir, fs::copy_options::recursive);
    const pid_t pid = spawn_cli(demo_args(dir, 2), {}, t / "err");
    ASSERT_GT(pid, 0);
    std::this_thread::sleep_for(std::chrono::duration_cast<std::chrono::microseconds>(run_time * at));
    ::kill(pid, SIGTERM);
    const int code = wait_code(pid);
    const std::string err = read_bytes(t / "err");
    EXPECT_TRUE(code == 0 || code == 128 + SIGTERM) << code << ": " << err;
    if (code != 0) {
      EXPECT_EQ(err, "cleanpath: interrupted; no output was left half-written\n");
    }
    const auto now = stable(tree(dir));
    if (now == old_set) {
      ++saw_old;
    } else if (now == new_set) {
      ++saw_new;
    } else {
      std::string diff;
      for (const auto& [k, v] : now)
        diff += k + (old_set.count(k) && old_set.at(k) == v ? " old" : new_set.count(k) && new_set.at(k) == v ? " new" : " other") + "\n";
      ADD_FAILURE() << "a mix of the old and the new set:\n" << diff;
    }
  }
  EXPECT_GT(saw_old, 0) << "no signal came during the run";
}

}  // namespace
}  // namespace cleanpath::test
