#include <gtest/gtest.h>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;

TEST(Error, FormatsFileMessageAndLocation) {
  EXPECT_STREQ(Error("scan.ply", "truncated", Location::byte(1234)).what(),
               "scan.ply: truncated (at byte 1234)");
  EXPECT_STREQ(Error("a.xyz", "bad number", Location::line(7)).what(), "a.xyz: bad number (at line 7)");
  EXPECT_STREQ(Error("job.yaml", "unknown key", Location::at_key("plan.x")).what(),
               "job.yaml: unknown key (at key 'plan.x')");
  EXPECT_STREQ(Error("no file").what(), "no file");
}

TEST(AtomicFile, CommitReplacesAndAbortLeavesPreviousIntact) {
  test::TempDir dir;
  const auto dst = dir / "out.txt";
  write_file_atomic(dst, "first");
  EXPECT_EQ(test::read_bytes(dst), "first");
  {
    AtomicFile f(dst);
    f.write("second, never committed");
  }  // destroyed without commit
  EXPECT_EQ(test::read_bytes(dst), "first");
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.txt"});  // no temp file left
  write_file_atomic(dst, "third");
  EXPECT_EQ(test::read_bytes(dst), "third");
}

TEST(MappedFile, MissingFileAndDirectoryAreErrorsNamingTheFile) {
  test::TempDir dir;
  try {
    MappedFile m(dir / "nope.ply");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nope.ply"), std::string::npos);
  }
  EXPECT_THROW(MappedFile m(dir.path()), Error);
  test::write_bytes(dir / "empty", "");
  MappedFile empty(dir / "empty");
  EXPECT_EQ(empty.size(), 0u);
}
