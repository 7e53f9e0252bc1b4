// Atomic outputs (issue 8): every output goes through core/file.hpp (temporary name in the same
// directory + rename), so a run that fails or is interrupted (SIGINT, SIGTERM) leaves the previous
// outputs intact and no temporary file behind.
#include <gtest/gtest.h>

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

#include <nlohmann/json.hpp>

#include "support/test_support.hpp"


namespace cleanpath::test {
namespace {
namespace fs = std::filesystem;

/// The cleanpath binary started in the background, stdout/stderr into files of `io`.
struct Background {
  pid_t pid = -1;
  fs::path err;
  Background(const std::vector<std::string>& args, const TempDir& io)
      : pid(cleanpath::test::spawn_cli(args, {}, io / "stderr")), err(io / "stderr") {}
  /// Exit code, or 128 + signal when killed by one.
  int wait() {
    int status = 0;
    waitpid(pid, &status, 0);
    pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  bool running() {
    int status = 0;
    return waitpid(pid, &status, WNOHANG) == 0;  // (reaps it if it ended; only used before wait())
  }
  ~Background() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
};

bool is_temp(const std::string& name) { return name.size() > 1 && name[0] == '.' && name.find(".tmp-") != std::string::npos; }

std::vector<std::string> temp_files(const fs::path& dir) {
  std::vector<std::string> t;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (is_temp(e.path().filename().string())) t.push_back(e.path().filename().string());
  return t;
}

std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::directory_iterator(dir)) m[e.path().filename().string()] = read_bytes(e.path());
  return m;
}

/// Starts `args`, waits until an output is being written (a temporary file exists in `dir`) and
/// sends `sig`. Returns the exit code; `caught` tells whether the signal came during a write.
int interrupt_during_write(const std::vector<std::string>& args, const fs::path& dir, int sig, bool& caught,
                           std::string& err) {
  TempDir io;
  Background bg(args, io);
  EXPECT_GT(bg.pid, 0);
  caught = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (std::chrono::steady_clock::now() < deadline) {
    if (!temp_files(dir).empty()) {
      caught = true;
      break;
    }
    if (!bg.running()) {
      bg.pid = -1;
      err = read_bytes(bg.err);
      return -1;  // it finished without our seeing a write
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  ::kill(bg.pid, sig);
  const int code = bg.wait();
  err = read_bytes(bg.err);
  return code;
}

/// After an interrupted run: no temporary file, and every output is the previous one byte for byte
/// or (renamed into place just before the signal) a complete file that cleanpath reads.
void expect_intact(const fs::path& dir, const std::map<std::string, std::string>& before) {
  EXPECT_TRUE(temp_files(dir).empty()) << testing::PrintToString(temp_files(dir));
  for (const auto& [name, bytes] : before) {
    const fs::path p = dir / name;
    ASSERT_TRUE(fs::exists(p)) << name << " was removed";
    const std::string now = read_bytes(p);
    if (now == bytes) continue;
    const std::string ext = p.extension().string();
    if (ext == ".ply" || ext == ".pcd") {
      const CliResult r = run_cli({"info", p.string()});
      EXPECT_EQ(r.exit_code, 0) << name << " changed and is not a complete cloud: " << r.err;
    } else {
      ADD_FAILURE() << name << " changed during the interrupted run";
    }
  }
}

TEST(AtomicOutputs, DemoInterruptedBySigtermKeepsThePreviousOutputs) {
  TempDir t;
  const fs::path dir = t / "demo";
  const CliResult first = run_cli({"-q", "demo", "-o", dir.string(), "--points", "20000"});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const auto before = snapshot(dir);
  ASSERT_GE(before.size(), 8u);
  bool caught = false;
  std::string err;
  const int code = interrupt_during_write({"-q", "demo", "-o", dir.string(), "--points", "1500000"}, dir, SIGTERM,
                                          caught, err);
  ASSERT_TRUE(caught) << "the demo ended before writing anything we could interrupt: " << err;
  EXPECT_EQ(code, 128 + SIGTERM) << err;
  EXPECT_NE(err.find("interrupted"), std::string::npos) << err;
  expect_intact(dir, before);
}

TEST(AtomicOutputs, FilterInterruptedBySigintKeepsThePreviousOutput) {
  TempDir t;
  const fs::path big = t / "big.ply", small = t / "small.ply", dir = t / "out", out = dir / "filtered.xyz";
  ASSERT_EQ(run_cli({"-q", "synth", "radome", "-o", small.string(), "--points", "20000"}).exit_code, 0);
  ASSERT_EQ(run_cli({"-q", "synth", "radome", "-o", big.string(), "--points", "2000000"}).exit_code, 0);
  // The previous output: the small scan filtered.
  const CliResult first = run_cli({"-q", "filter", small.string(), out.string()});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const auto before = snapshot(dir);
  // No voxel grid and no outlier removal: 2 M points written as text, a write long enough to catch.
  bool caught = false;
  std::string err;
  const int code = interrupt_during_write({"-q", "filter", "--voxel", "0", "--no-sor", big.string(), out.string()},
                                          dir, SIGINT, caught, err);
  ASSERT_TRUE(caught) << "the filter ended before we saw it write: " << err;
  EXPECT_EQ(code, 128 + SIGINT) << err;
  expect_intact(dir, before);
}

TEST(AtomicOutputs, SignalBeforeAnyWriteLeavesNothing) {
  TempDir t;
  const fs::path dir = t / "demo";
  TempDir io;
  Background bg({"-q", "demo", "-o", dir.string(), "--points", "3000000"}, io);
  ASSERT_GT(bg.pid, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // inside the scanner simulation
  ::kill(bg.pid, SIGINT);
  const int code = bg.wait();
  EXPECT_TRUE(code == 128 + SIGINT) << code << ": " << read_bytes(bg.err);
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    EXPECT_TRUE(temp_files(dir).empty());
  }
}

// All-or-nothing outputs (issue 14): a `plan` rerun that would refuse the plan, stopped by SIGTERM
// while it stages its outputs, leaves the previous set (its plan.json and its programs) or the new
// one (a refused plan.json and no program), never the new plan beside the old programs, and no
// staging folder.
TEST(AtomicOutputs, PlanInterruptedWhileStagingLeavesTheOldSetOrTheNewOne) {
  TempDir t;
  const fs::path dir = t / "cell";
  const CliResult first = run_cli({"-q", "demo", "-o", dir.string(), "--points", "150000"});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  ASSERT_TRUE(fs::is_directory(dir / "rapid"));
  const std::string old_plan = read_bytes(dir / "plan.json");
  const std::vector<std::string> args = {"-q", "plan", (dir / "scan.ply").string(), "-o", dir.string(), "--set",
                                         "robot.calibration=" + (dir / "calib.yaml").string(), "--set",
                                         "tool.mount_tilt_deg=30", "--set", "safety.workspace=[0, 0, 0, 1, 1, 1]"};
  TempDir io;
  Background bg(args, io);
  ASSERT_GT(bg.pid, 0);
  bool staging = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (!staging && std::chrono::steady_clock::now() < deadline && bg.running()) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.path().filename().string().rfind(".cleanpath-set.tmp-", 0) == 0) staging = true;
    if (!staging) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  if (staging) ::kill(bg.pid, SIGTERM);
  const int code = staging ? bg.wait() : 3;
  if (!staging) bg.pid = -1;
  EXPECT_TRUE(code == 128 + SIGTERM || code == 3) << code << ": " << read_bytes(io / "stderr");
  EXPECT_TRUE(temp_files(dir).empty()) << testing::PrintToString(temp_files(dir));
  const std::string now = read_bytes(dir / "plan.json");
  if (now == old_plan) {
    for (const char* d : {"rapid", "krl", "urscript", "csv"}) EXPECT_TRUE(fs::is_directory(dir / d)) << d;
  } else {
    const auto j = nlohmann::json::parse(now);
    EXPECT_EQ(j["verdict"], "refused");
    for (const char* d : {"rapid", "krl", "urscript", "csv"}) EXPECT_FALSE(fs::exists(dir / d)) << d;
  }
  EXPECT_TRUE(fs::exists(dir / "scan.ply"));
  EXPECT_TRUE(fs::exists(dir / "calib.yaml"));
  if (!staging) GTEST_SKIP() << "the plan ended before its staging folder was seen";
}

// The static half of the guarantee: no source file outside core/file.cpp opens a file for writing
// by itself (every writer must use AtomicFile / write_file_atomic).
TEST(AtomicOutputs, NoOutputBypassesAtomicFile) {
  const fs::path root = CLEANPATH_SOURCE_DIR;
  // (Plain substrings: std::regex trips GCC 12's -Wmaybe-uninitialized in the asan build.)
  const char* const raw[] = {"std::ofstream", "fopen(", "cv::imwrite", "O_CREAT", "O_WRONLY", "std::fstream "};
  std::size_t scanned = 0;
  for (const char* sub : {"src", "apps", "include"}) {
    for (const auto& e : fs::recursive_directory_iterator(root / sub)) {
      const std::string ext = e.path().extension().string();
      if (ext != ".cpp" && ext != ".hpp") continue;
      if (e.path() == root / "src" / "core" / "file.cpp") continue;
      ++scanned;
      std::ifstream f(e.path());
      std::string line;
      for (int n = 1; std::getline(f, line); ++n)
        for (const char* r : raw)
          EXPECT_EQ(line.find(r), std::string::npos) << e.path() << ":" << n << ": writes a file without AtomicFile: " << line;
    }
  }
  EXPECT_GT(scanned, 20u);
}

}  // namespace
}  // namespace cleanpath::test
