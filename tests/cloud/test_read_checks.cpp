// Checks every reader shares (issue 15): file content quoted safely in messages (quote()),
// inputs that are not regular files (FIFO, a pipe on /dev/stdin) read like files, and the float32
// precision check of read_cloud for coordinates far from the origin.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <string>
#include <thread>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;
namespace fs = std::filesystem;

namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string small_ply() {
  return "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
         "end_header\n0 0 0\n100 0 0\n0 100 0\n0 0 100\n";
}

/// Makes a FIFO and writes `bytes` into it from a thread (the write blocks until a reader opens it).
class Fifo {
 public:
  Fifo(const fs::path& p, std::string bytes) : path_(p) {
    if (::mkfifo(p.c_str(), 0600) != 0) throw std::runtime_error("mkfifo failed");
    writer_ = std::thread([p, b = std::move(bytes)] {
      const int fd = ::open(p.c_str(), O_WRONLY);
      if (fd < 0) return;
      for (std::size_t done = 0; done < b.size();) {
        const ssize_t w = ::write(fd, b.data() + done, b.size() - done);
        if (w <= 0) break;  // the reader gave up (EPIPE; SIGPIPE is ignored below)
        done += static_cast<std::size_t>(w);
      }
      ::close(fd);
    });
  }
  ~Fifo() { writer_.join(); }
  Fifo(const Fifo&) = delete;
  Fifo& operator=(const Fifo&) = delete;

 private:
  fs::path path_;
  std::thread writer_;
};

}  // namespace

TEST(Quote, EscapesControlCharactersAndBadUtf8KeepsText) {
  EXPECT_EQ(quote("five"), "'five'");
  EXPECT_EQ(quote(""), "''");
  EXPECT_EQ(quote("\x1b[31mred\x1b[0m"), "'\\x1b[31mred\\x1b[0m'");
  EXPECT_EQ(quote(std::string("a\0b", 3)), "'a\\x00b'");
  EXPECT_EQ(quote("a\nb\rc\td\x7f"), "'a\\nb\\rc\\td\\x7f'");
  EXPECT_EQ(quote("déjà 10°"), "'déjà 10°'");                   // valid UTF-8 kept
  EXPECT_EQ(quote("\xc2\x9b" "2J"), "'\\xc2\\x9b2J'");          // C1 CSI, UTF-8 encoded
  EXPECT_EQ(quote("\x9b" "2J"), "'\\x9b2J'");                   // C1 CSI, raw byte
  EXPECT_EQ(quote("\xe2\x82"), "'\\xe2\\x82'");                 // cut-off sequence
  EXPECT_EQ(quote("\xc0\xaf"), "'\\xc0\\xaf'");                 // overlong
  EXPECT_EQ(quote("abcdefgh", 4), "'abcd...'");
  EXPECT_EQ(quote("ab\xc3\xa9zz", 3), "'ab\xc3\xa9...'");       // cut at a character boundary
}

TEST(NonRegularInput, FifoIsReadLikeAFile) {
  test::TempDir dir;
  const fs::path p = dir / "scan.ply";
  Fifo fifo(p, small_ply());
  ReadOptions ro;
  ro.units = Units::mm;
  const PointCloud c = read_cloud(p, ro);  // was: "empty file, not a PLY file" (size 0 mapped)
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c.positions[3], Eigen::Vector3f(0, 0, 100));
}

TEST(NonRegularInput, CliInfoReadsAFifoAndAPipeOnDevStdin) {
  test::TempDir dir;
  {
    const fs::path p = dir / "fifo.ply";
    Fifo fifo(p, small_ply());
    const auto r = test::run_cli({"info", p.string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(contains(r.out, "points read     4 of 4")) << r.out;
  }
  // cat scan.ply | cleanpath info /dev/stdin --format ply
  test::write_bytes(dir / "scan.ply", small_ply());
  const std::string cmd = "cat '" + (dir / "scan.ply").string() + "' | '" + std::string(CLEANPATH_CLI) +
                          "' info /dev/stdin --format ply > '" + (dir / "out").string() + "' 2> '" +
                          (dir / "err").string() + "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << test::read_bytes(dir / "err");
  EXPECT_TRUE(contains(test::read_bytes(dir / "out"), "points read     4 of 4")) << test::read_bytes(dir / "out");
}

TEST(NonRegularInput, StreamIsBoundedByThePointLimitAndEmptyIsEmpty) {
  test::TempDir dir;
  {
    // 1 KiB per point + 1 MiB: --max-points 10 stops a 2 MiB stream.
    const fs::path p = dir / "big.xyz";
    std::string body;
    while (body.size() < (2u << 20)) body += "1 2 3\n";
    ::signal(SIGPIPE, SIG_IGN);
    Fifo fifo(p, body);
    ReadOptions ro;
    ro.max_points = 10;
    try {
      read_cloud(p, ro);
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_TRUE(contains(e.what(), "not a regular file, and it sends more than 1058816 bytes")) << e.what();
    }
  }
  {
    const fs::path p = dir / "empty.ply";
    Fifo fifo(p, "");
    try {
      read_cloud(p);
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_TRUE(contains(e.what(), "empty file")) << e.what();
    }
  }
  // A regular file is still mapped, whatever the stream bound.
  test::write_bytes(dir / "f.txt", "abc");
  const MappedFile m(dir / "f.txt", 1);
  EXPECT_EQ(m.view(), "abc");
}

TEST(FloatPrecision, FarFromTheOriginWarnsThenRefuses) {
  test::TempDir dir;
  const auto cloud_at = [](float offset) {
    PointCloud c;
    for (int i = 0; i < 50; ++i)
      c.positions.emplace_back(offset + static_cast<float>(i % 5) * 100.0f, static_cast<float>(i / 5) * 100.0f,
                               static_cast<float>(i % 3) * 50.0f);
    return c;
  };
  // 100 km from the origin: float spacing 0.0078 mm, fine. 200 km: 0.0156 mm, a warning.
  write_cloud(dir / "near.ply", cloud_at(1.0e5f));
  write_cloud(dir / "far.ply", cloud_at(2.0e5f));
  write_cloud(dir / "site.ply", cloud_at(1.0e7f));  // 10 km: 1 mm spacing
  auto r = test::run_cli({"info", "--units", "mm", (dir / "near.ply").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  r = test::run_cli({"info", "--units", "mm", (dir / "far.ply").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "coordinates up to 200400 mm: float precision 0.0156 mm")) << r.err;
  r = test::run_cli({"info", "--units", "mm", (dir / "site.ply").string()});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "site.ply: coordinates up to 1.00004e+07 mm: float precision 1 mm; move the origin "
                              "near the part"))
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // Checked in mm, after the unit conversion: 10 km given in metres is refused too.
  PointCloud m = cloud_at(0.0f);
  for (auto& p : m.positions) p = p / 1000.0f + Eigen::Vector3f(1.0e4f, 0, 0);
  write_cloud(dir / "metres.ply", m);
  ReadOptions ro;
  ro.units = Units::m;
  EXPECT_THROW(read_cloud(dir / "metres.ply", ro), Error);
}
