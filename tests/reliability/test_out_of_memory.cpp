// A machine that cannot hold the input gets one error line and exit code 2, not an OOM kill: the
// CLI runs under an address-space limit (RLIMIT_AS) too small for outlier removal on 2 M points.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "support/test_support.hpp"

namespace cleanpath::test {
namespace {
namespace fs = std::filesystem;

#if !CLEANPATH_UNDER_ASAN
/// Runs the CLI with the address space limited to `bytes`; returns the exit code, stderr in `err`.
int run_limited(const std::vector<std::string>& args, rlim_t bytes, const fs::path& err_file, std::string& err) {
  std::vector<std::string> argv_s{CLEANPATH_CLI};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const rlimit lim{bytes, bytes};
    ::setrlimit(RLIMIT_AS, &lim);
    const int fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 2);
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  err = read_bytes(err_file);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}
#endif

TEST(OutOfMemory, IsOneErrorLineNotACrash) {
#if CLEANPATH_UNDER_ASAN
  // ASan reserves terabytes of shadow address space (RLIMIT_AS cannot apply), and its allocator
  // aborts rather than throw std::bad_alloc when an allocation limit is hit: nothing to test here.
  GTEST_SKIP() << "ASan reserves terabytes of shadow address space; an RLIMIT_AS test cannot run under it";
#else
  TempDir t;
  const fs::path scan = t / "scan.ply", out = t / "out";
  ASSERT_EQ(run_cli({"-q", "synth", "radome", "-o", scan.string(), "--points", "2000000"}).exit_code, 0);
  std::string err;
  // The address space the program needs to start at all (its shared libraries): bisect on --version.
  rlim_t lo = rlim_t{16} << 20, hi = rlim_t{4} << 30;
  ASSERT_EQ(run_limited({"--version"}, hi, t / "stderr", err), 0) << err;
  while (hi - lo > (rlim_t{4} << 20)) {
    const rlim_t mid = lo + (hi - lo) / 2;
    (run_limited({"--version"}, mid, t / "stderr", err) == 0 ? hi : lo) = mid;
  }
  // 2 M points need ~48 MB mapped + 48 MB read + ~90 MB for outlier removal (DEVELOPERS.md,
  // memory): 80 MB above the start-up need cannot hold them.
  const int code = run_limited({"--threads", "1", "filter", "--voxel", "0", scan.string(), (out / "f.ply").string()},
                               hi + (rlim_t{80} << 20), t / "stderr", err);
  EXPECT_EQ(code, 2) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_TRUE(err.find("out of memory") != std::string::npos ||
              err.find("Cannot allocate memory") != std::string::npos)
      << err;
  std::error_code ec;
  EXPECT_TRUE(!fs::exists(out, ec) || fs::is_empty(out, ec));
#endif
}

}  // namespace
}  // namespace cleanpath::test
