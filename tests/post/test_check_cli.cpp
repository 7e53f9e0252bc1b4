// cleanpath check-program as a user runs it: a good module exits 0 with "ok", a bad one exits 2
// with one FILE:LINE: line per problem, an unreadable file is one error line; every dialect the
// writers produce passes.
#include <gtest/gtest.h>

#include "cleanpath/post/program.hpp"
#include "post/program_fixture.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;
using test::run_cli;

namespace {
const char* const kGood =
    "MODULE Good\n"
    "  CONST robtarget p1 := [[0,0,100],[0,1,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\n"
    "  PROC main()\n"
    "    MoveL p1, v100, fine, tool0;\n"
    "  ENDPROC\n"
    "ENDMODULE\n";
}  // namespace

TEST(CheckProgramCli, GoodExitsZeroBadExitsTwo) {
  test::TempDir dir;
  test::write_bytes(dir / "good.mod", kGood);
  const auto ok = run_cli({"check-program", (dir / "good.mod").string()});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_EQ(ok.out.rfind("ok", 0), 0u) << ok.out;
  EXPECT_TRUE(ok.err.empty()) << ok.err;

  std::string bad = kGood;
  bad.replace(bad.find("[0,1,0,0]"), 9, "[0,0.9,0,0]");
  bad.replace(bad.find("MoveL p1"), 8, "MoveL p2");
  test::write_bytes(dir / "bad.mod", bad);
  const auto r = run_cli({"check-program", (dir / "bad.mod").string()});
  EXPECT_EQ(r.exit_code, 2);
  const std::string f = (dir / "bad.mod").string();
  EXPECT_NE(r.err.find(f + ":2: robtarget p1: rot quaternion norm 0.900000000"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(f + ":4: MoveL argument 1 (ToPoint): robtarget 'p2' is not declared"), std::string::npos)
      << r.err;
  int lines = 0;
  for (char c : r.err) lines += c == '\n';
  EXPECT_EQ(lines, 2) << r.err;

  const auto missing = run_cli({"check-program", (dir / "none.mod").string()});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_EQ(missing.err.rfind("cleanpath: error: ", 0), 0u) << missing.err;
  const auto unknown = run_cli({"check-program", (dir / "x.txt").string()});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("unknown program dialect"), std::string::npos) << unknown.err;
}

TEST(CheckProgramCli, EveryWrittenDialectPasses) {
  test::TempDir dir;
  std::vector<std::string> args{"check-program"};
  for (const std::string& d : post_dialects())
    for (const PostFile& f : post_program(test::fixture_program(), d)) {
      test::write_bytes(dir / f.name, f.content);
      args.push_back((dir / f.name).string());
    }
  const auto r = run_cli(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ok (7 files)"), std::string::npos) << r.out;
}
