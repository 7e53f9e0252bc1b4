// Wrong units and absurd sizes (issue 15, class 4): a part outside the size a robot cell can clean
// is refused right after preprocessing, before the costly stages, with the --units that would put
// it in range. Before, `--units m` on a millimetre scan ran past 120 s and was killed unexplained.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "cleanpath/cloud/io.hpp"
#include "../support/test_support.hpp"

namespace cleanpath {
namespace {

std::size_t lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

/// The size the hint says the part would have ("it would measure N mm"), or -1.
double hinted_mm(const std::string& err) {
  const auto at = err.find("it would measure ");
  return at == std::string::npos ? -1 : std::atof(err.c_str() + at + 17);
}

struct Scans {
  test::TempDir dir;
  std::string mm;  ///< an ogive 1200 x 900 mm, in mm
  Scans() {
    mm = (dir / "scan.ply").string();
    const auto r = test::run_cli({"-q", "synth", "radome", "-o", mm, "--points", "20000", "--noise", "0.2"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
  }
};
const Scans& scans() {
  static const Scans s;
  return s;
}

TEST(PartSize, MillimetreScanReadAsMetresIsRefusedWithTheUnitsHint) {
  const Scans& s = scans();
  for (const char* units : {"m", "in"}) {
    SCOPED_TRACE(units);
    const auto r = test::run_cli({"plan", s.mm, "--units", units, "-o", (s.dir / "out").string()});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(lines(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find("scan.ply"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("more than scan.max_size_mm"), std::string::npos) << r.err;
    // Read in mm it measures the ogive's 1200 mm length, its largest side (the sparse sampled tip
    // ends a few mm short of it).
    EXPECT_NE(r.err.find("--units mm"), std::string::npos) << r.err;
    EXPECT_NEAR(hinted_mm(r.err), 1200, 20) << r.err;
    EXPECT_FALSE(std::filesystem::exists(s.dir / "out" / "plan.json"));
  }
}

TEST(PartSize, MetreScanReadAsMillimetresIsRefusedWithTheUnitsHint) {
  const Scans& s = scans();
  PointCloud c = read_cloud(s.mm);
  for (auto& p : c.positions) p *= 0.001f;  // the same part, written in metres
  const auto m = s.dir / "scan_m.xyz";
  write_cloud(m, c);
  const auto r = test::run_cli({"plan", m.string(), "-o", (s.dir / "out_m").string()});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(lines(r.err), 1u) << r.err;  // the "looks like metres" warning is folded into the error line
  EXPECT_NE(r.err.find("less than scan.min_size_mm"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--units m"), std::string::npos) << r.err;
  EXPECT_NEAR(hinted_mm(r.err), 1200, 20) << r.err;
  // With the right units it plans.
  const auto ok = test::run_cli({"-q", "plan", m.string(), "--units", "m", "-o", (s.dir / "out_ok").string(),
                                 "--set", "output.formats=[csv]"});
  EXPECT_NE(ok.exit_code, 2) << ok.err;
}

TEST(PartSize, TheLimitsAreJobKeys) {
  const Scans& s = scans();
  const auto r = test::run_cli({"plan", s.mm, "-o", (s.dir / "out_k").string(), "--set", "scan.max_size_mm=1000"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("more than scan.max_size_mm = 1000 mm"), std::string::npos) << r.err;
  const auto q = test::run_cli({"plan", s.mm, "-o", (s.dir / "out_q").string(), "--set", "scan.min_size_mm=1500"});
  EXPECT_EQ(q.exit_code, 2) << q.err;
  EXPECT_NE(q.err.find("less than scan.min_size_mm = 1500 mm"), std::string::npos) << q.err;
}

}  // namespace
}  // namespace cleanpath
