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

// Issue 15, class 8: one line always. A newline in a key or file name, a NUL or an ESC sequence
// from a file's content must neither split the line, nor cut "(at line N)" off, nor reach the
// terminal raw.
TEST(Error, WhatIsOnePrintableLineWhateverTheMessageHolds) {
  using namespace std::string_literals;
  const Error nul("scan.xyz", "bad number '1\0x'"s, Location::line(9));
  EXPECT_STREQ(nul.what(), "scan.xyz: bad number '1\\x00x' (at line 9)");
  const Error nl("job.yaml", "unknown key", Location::at_key("seg\nment.h_mm"));
  EXPECT_STREQ(nl.what(), "job.yaml: unknown key (at key 'seg\\nment.h_mm')");
  const Error esc("a\x1b[31mred.ply", "empty file");
  EXPECT_STREQ(esc.what(), "a\\x1b[31mred.ply: empty file");
  EXPECT_STREQ(Error("C1 \xc2\x9b CSI, tab\tkept escaped, UTF-8 \xc2\xb2 kept").what(),
               "C1 \\xc2\\x9b CSI, tab\\tkept escaped, UTF-8 \xc2\xb2 kept");
  // Idempotent: a message quoted once (quote()) and escaped again reads the same.
  EXPECT_EQ(printable(printable("x\x01\n\xff")), printable("x\x01\n\xff"));
  EXPECT_EQ(printable("x\x01\n\xff"), "x\\x01\\n\\xff");
  for (const char* w : {nul.what(), nl.what(), esc.what()})
    for (const char* c = w; *c; ++c) EXPECT_FALSE(static_cast<unsigned char>(*c) < 0x20 || *c == 0x7f) << w;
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
