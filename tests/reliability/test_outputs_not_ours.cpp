// Outputs over things that are not ours (issue 15, classes 1 and 8): a FIFO or a device is written
// through, never replaced by a file; a symbolic link is followed to its target; an output that is
// the command's input (the scan, the job file) is refused before any work; any legal file name
// (up to NAME_MAX) works as an output.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "support/test_support.hpp"

namespace cleanpath::test {
namespace {
namespace fs = std::filesystem;

/// A small synthetic scan (fast to read and write).
fs::path small_scan(const TempDir& t, const std::string& name = "scan.ply") {
  const fs::path p = t / name;
  const CliResult r = run_cli({"-q", "synth", "radome", "-o", p.string(), "--points", "3000"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return p;
}

bool is_fifo_node(const fs::path& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISFIFO(st.st_mode);
}
bool is_char_device(const fs::path& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

void expect_one_error_line(const CliResult& r, const std::string& text) {
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("cleanpath: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(text), std::string::npos) << "expected '" << text << "' in: " << r.err;
}

// Before: the temporary was renamed over the FIFO, which became a regular file, and the reader got nothing.
TEST(OutputsNotOurs, FifoOutputIsWrittenThroughAndStaysAFifo) {
  TempDir t;
  const fs::path scan = small_scan(t), fifo = t / "cloud.xyz", plain = t / "plain.xyz";
  ASSERT_EQ(run_cli({"-q", "convert", scan.string(), plain.string()}).exit_code, 0);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  // The reader is open before the writer starts (non-blocking: no hang when nothing comes).
  const int rd = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  ASSERT_GE(rd, 0);
  const pid_t pid = spawn_cli({"-q", "convert", scan.string(), fifo.string()}, {}, t / "err");
  ASSERT_GT(pid, 0);
  std::string got;
  char buf[65536];
  int status = 0;
  bool ended = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{rd, POLLIN, 0};
    ::poll(&p, 1, 20);
    for (ssize_t n; (n = ::read(rd, buf, sizeof buf)) > 0;) got.append(buf, static_cast<std::size_t>(n));
    if (ended) break;  // drained once more after the writer ended
    ended = ::waitpid(pid, &status, WNOHANG) == pid;
  }
  ::close(rd);
  if (!ended) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
  }
  ASSERT_TRUE(ended) << "convert into a FIFO did not end";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << read_bytes(t / "err");
  EXPECT_TRUE(is_fifo_node(fifo)) << "the FIFO was replaced";
  EXPECT_EQ(got, read_bytes(plain)) << "the reader did not get the cloud";
  for (const auto& e : fs::directory_iterator(t.path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

// Before: as root the rename replaced the device node (a real /dev/null became a regular file).
TEST(OutputsNotOurs, CharacterDeviceOutputIsWrittenThroughNotReplaced) {
  TempDir t;
  const fs::path scan = small_scan(t);
  fs::path dev = t / "null.ply";
  if (::mknod(dev.c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0) {
    // Without the right to create a node nobody can replace /dev/null either: use it (read its type only).
    if (::geteuid() == 0) GTEST_SKIP() << "mknod failed as root (" << std::strerror(errno) << ")";
    dev = "/dev/null";
  }
  ASSERT_TRUE(is_char_device(dev));
  const CliResult r = run_cli({"-q", "convert", scan.string(), dev.string(), "--out-format", "ply"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(is_char_device(dev)) << dev << " is no longer a character device";
  EXPECT_TRUE(is_char_device("/dev/null"));
}

// Before: the link itself was replaced by a regular file and its target kept the old contents.
TEST(OutputsNotOurs, SymlinkOutputWritesItsTargetAndStaysALink) {
  TempDir t;
  const fs::path scan = small_scan(t), plain = t / "plain.ply";
  ASSERT_EQ(run_cli({"-q", "convert", scan.string(), plain.string()}).exit_code, 0);
  fs::create_directories(t / "store");
  write_bytes(t / "store/target.ply", "old");
  fs::create_symlink("store/target.ply", t / "link.ply");
  fs::create_symlink("store/new.ply", t / "dangling.ply");
  for (const char* name : {"link.ply", "dangling.ply"}) {
    const CliResult r = run_cli({"-q", "convert", scan.string(), (t / name).string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(fs::is_symlink(t / name)) << name << " was replaced";
  }
  EXPECT_EQ(read_bytes(t / "store/target.ply"), read_bytes(plain));
  EXPECT_EQ(read_bytes(t / "store/new.ply"), read_bytes(plain));
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(t / "store")) left.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  EXPECT_EQ(left, (std::vector<std::string>{"new.ply", "target.ply"})) << "temporary files left";
}

// Before: `filter s.ply s.ply` (or a hard link of it) overwrote the scan with its own filtered copy.
TEST(OutputsNotOurs, OutputThatIsTheInputScanIsRefusedBeforeWork) {
  TempDir t;
  const fs::path scan = small_scan(t);
  const std::string bytes = read_bytes(scan);
  fs::create_hard_link(scan, t / "hard.ply");
  fs::create_symlink("scan.ply", t / "soft.ply");
  for (const char* out : {"scan.ply", "hard.ply", "soft.ply"}) {
    SCOPED_TRACE(out);
    const CliResult f = run_cli({"filter", scan.string(), (t / out).string()});
    expect_one_error_line(f, "is the input scan");
    EXPECT_TRUE(f.out.empty()) << "work was done: " << f.out;
    const CliResult c = run_cli({"convert", scan.string(), (t / out).string()});
    expect_one_error_line(c, "is the input scan");
    EXPECT_EQ(read_bytes(scan), bytes);
  }
  EXPECT_EQ(t.entries(), (std::vector<std::string>{"hard.ply", "scan.ply", "scan.truth.json", "soft.ply"}));
}

// Before: `plan OUT/surface.ply -o OUT` replaced its own scan with the new surface.ply, and a job
// file named like an output (OUT/plan.json) was replaced by the plan.
TEST(OutputsNotOurs, PlanOutputThatIsTheInputScanOrJobFileIsRefusedBeforeWork) {
  TempDir t;
  const fs::path scan = small_scan(t), out = t / "out";
  fs::create_directories(out);
  fs::copy_file(scan, out / "surface.ply");
  const std::string bytes = read_bytes(out / "surface.ply");
  const CliResult r = run_cli({"plan", (out / "surface.ply").string(), "-o", out.string()});
  expect_one_error_line(r, "is the input scan");
  EXPECT_TRUE(r.out.empty()) << "work was done: " << r.out;
  EXPECT_EQ(read_bytes(out / "surface.ply"), bytes);

  const fs::path job_dir = t / "job";
  fs::create_directories(job_dir);
  write_bytes(job_dir / "plan.json", "{}\n");  // a job file (JSON is YAML) where plan.json goes
  const CliResult j = run_cli({"plan", scan.string(), "-c", (job_dir / "plan.json").string(), "-o", job_dir.string()});
  expect_one_error_line(j, "is the input job file");
  EXPECT_TRUE(j.out.empty()) << "work was done: " << j.out;
  EXPECT_EQ(read_bytes(job_dir / "plan.json"), "{}\n");
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(job_dir)) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, (std::vector<std::string>{"plan.json"}));
}

// Class 8: before, `.NAME.tmp-PID-N` exceeded NAME_MAX for names above ~236 characters.
TEST(OutputsNotOurs, TheLongestLegalFileNameWorks) {
  TempDir t;
  const fs::path scan = small_scan(t), plain = t / "plain.ply";
  ASSERT_EQ(run_cli({"-q", "convert", scan.string(), plain.string()}).exit_code, 0);
  const std::string name = std::string(251, 'a') + ".ply";  // 255 characters: NAME_MAX
  const CliResult r = run_cli({"-q", "convert", scan.string(), (t / name).string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_bytes(t / name), read_bytes(plain));
  EXPECT_EQ(t.entries(), (std::vector<std::string>{name, "plain.ply", "scan.ply", "scan.truth.json"}));
}

}  // namespace
}  // namespace cleanpath::test
