// OutputSet (core/file.hpp, issue 14): a folder holds the outputs of the last committed set only;
// files the previous set did not write are never touched; an uncommitted or failed set changes
// nothing.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "support/test_support.hpp"

namespace cleanpath {
namespace {
namespace fs = std::filesystem;

/// Every file under `dir`, relative, sorted ("a/b" for folders).
std::vector<std::string> tree(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (!e.is_directory()) out.push_back(e.path().lexically_relative(dir).generic_string());
  std::sort(out.begin(), out.end());
  return out;
}

using Files = std::vector<std::pair<std::string, std::string>>;
void commit_set(const fs::path& dir, const Files& files) {
  OutputSet set(dir);
  for (const auto& [name, text] : files) set.write(name, text);
  set.commit();
}

TEST(OutputSet, CommitWritesTheSetAndItsManifestAndLeavesNoStagingFolder) {
  test::TempDir t;
  const fs::path dir = t / "out";
  commit_set(dir, {{"plan.json", "{}"}, {"rapid/cleanpath.mod", "MODULE a"}, {"krl/cleanpath.src", "DEF a"}});
  EXPECT_EQ(tree(dir), (std::vector<std::string>{".cleanpath-outputs", "krl/cleanpath.src", "plan.json",
                                                 "rapid/cleanpath.mod"}));
  EXPECT_EQ(test::read_bytes(dir / ".cleanpath-outputs"), "krl/cleanpath.src\nplan.json\nrapid/cleanpath.mod\n");
  EXPECT_EQ(test::read_bytes(dir / "rapid/cleanpath.mod"), "MODULE a");
}

TEST(OutputSet, ASecondSetRemovesWhatItNoLongerHasAndKeepsForeignFiles) {
  test::TempDir t;
  const fs::path dir = t.path();
  test::write_bytes(dir / "scan.ply", "the user's scan");
  commit_set(dir, {{"plan.json", "1"},
                   {"rapid/cleanpath.mod", "main 1"},
                   {"rapid/cleanpath_1.mod", "m1"},
                   {"rapid/cleanpath_2.mod", "m2"},
                   {"rapid/cleanpath_3.mod", "m3"},
                   {"krl/cleanpath.src", "src"},
                   {"krl/cleanpath.dat", "dat"}});
  // A user's note in a program folder of ours: not ours to remove.
  test::write_bytes(dir / "krl/operator-notes.txt", "keep me");
  commit_set(dir, {{"plan.json", "2"}, {"rapid/cleanpath.mod", "main 2"}, {"rapid/cleanpath_1.mod", "m1'"},
                   {"rapid/cleanpath_2.mod", "m2'"}});
  EXPECT_EQ(tree(dir), (std::vector<std::string>{".cleanpath-outputs", "krl/operator-notes.txt", "plan.json",
                                                 "rapid/cleanpath.mod", "rapid/cleanpath_1.mod", "rapid/cleanpath_2.mod",
                                                 "scan.ply"}));
  EXPECT_EQ(test::read_bytes(dir / "plan.json"), "2");
  EXPECT_EQ(test::read_bytes(dir / "rapid/cleanpath_2.mod"), "m2'");
  EXPECT_EQ(test::read_bytes(dir / "scan.ply"), "the user's scan");
  // A set without programs: the program folders go (the user's note and its folder stay).
  commit_set(dir, {{"plan.json", "3"}});
  EXPECT_EQ(tree(dir), (std::vector<std::string>{".cleanpath-outputs", "krl/operator-notes.txt", "plan.json", "scan.ply"}));
  EXPECT_FALSE(fs::exists(dir / "rapid"));
}

TEST(OutputSet, AFolderOfOurFilesIsExchangedWhole) {
  test::TempDir t;
  const fs::path dir = t.path();
  commit_set(dir, {{"rapid/a.mod", "a"}, {"rapid/b.mod", "b"}});
  struct stat before {};
  ASSERT_EQ(::stat((dir / "rapid").c_str(), &before), 0);
  commit_set(dir, {{"rapid/a.mod", "a2"}});
  struct stat after {};
  ASSERT_EQ(::stat((dir / "rapid").c_str(), &after), 0);
  // A new folder took the old one's place in one rename (no reader sees a's new and b's old module).
  EXPECT_NE(before.st_ino, after.st_ino);
  EXPECT_EQ(tree(dir / "rapid"), std::vector<std::string>{"a.mod"});
}

TEST(OutputSet, WithoutCommitTheFolderIsUntouched) {
  test::TempDir t;
  const fs::path dir = t.path();
  commit_set(dir, {{"plan.json", "1"}, {"rapid/x.mod", "x"}});
  const auto before = tree(dir);
  {
    OutputSet set(dir);
    set.write("plan.json", "2");
    set.write("csv/x.csv", "c");
    EXPECT_TRUE(fs::exists(set.staging() / "csv/x.csv"));
  }  // an error before commit: the set is dropped
  EXPECT_EQ(tree(dir), before);
  EXPECT_EQ(test::read_bytes(dir / "plan.json"), "1");
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

TEST(OutputSet, AFailedSwapUndoesWhatItDid) {
  test::TempDir t;
  const fs::path dir = t.path();
  commit_set(dir, {{"plan.json", "1"}, {"krl/x.src", "k"}});
  // A user's FILE named like the new set's folder: the set cannot go in; the stale krl/ was
  // already moved out when that is found, and must come back.
  test::write_bytes(dir / "rapid", "a user's file");
  const auto before = tree(dir);
  {
    OutputSet set(dir);
    set.write("plan.json", "2");
    set.write("rapid/x.mod", "r");
    try {
      set.commit();
      ADD_FAILURE() << "commit over a foreign file succeeded";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("rapid"), std::string::npos) << e.what();
    }
  }  // (the failed set's staging folder goes with it)
  EXPECT_EQ(tree(dir), before);
  EXPECT_EQ(test::read_bytes(dir / "plan.json"), "1");
  EXPECT_EQ(test::read_bytes(dir / "krl/x.src"), "k");
  EXPECT_EQ(test::read_bytes(dir / "rapid"), "a user's file");
}

TEST(OutputSet, ADamagedManifestNamesNothingOutsideTheFolder) {
  test::TempDir t;
  const fs::path dir = t / "out";
  test::write_bytes(t / "precious.txt", "outside");
  fs::create_directories(dir);
  test::write_bytes(dir / ".cleanpath-outputs",
                    "../precious.txt\n" + (t / "precious.txt").string() + "\n./../precious.txt\nmine.txt\n");
  test::write_bytes(dir / "mine.txt", "listed: ours");
  commit_set(dir, {{"plan.json", "1"}});
  EXPECT_EQ(test::read_bytes(t / "precious.txt"), "outside");
  EXPECT_FALSE(fs::exists(dir / "mine.txt"));  // the one clean line was honoured
}

TEST(OutputSet, RejectsNamesOutsideTheSet) {
  test::TempDir t;
  OutputSet set(t.path());
  for (const char* bad : {"", "/etc/passwd", "../x", "a/../../x", ".cleanpath-outputs", "rapid/.cleanpath-x"})
    EXPECT_THROW(set.path(bad), Error) << bad;
  EXPECT_NO_THROW(set.path("rapid/cleanpath.mod"));
}

TEST(OutputSet, RemovesTheStagingFolderOfAKilledRun) {
  test::TempDir t;
  const fs::path dir = t.path();
  // A pid that is certainly gone: a child that has exited and been reaped.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);
  const fs::path stale = dir / (".cleanpath-set.tmp-" + std::to_string(child) + "-0");
  fs::create_directories(stale / "rapid");
  test::write_bytes(stale / "rapid/x.mod", "half");
  ASSERT_TRUE(fs::exists(stale));
  commit_set(dir, {{"plan.json", "1"}});
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_EQ(tree(dir), (std::vector<std::string>{".cleanpath-outputs", "plan.json"}));
}

TEST(OutputSet, SignalTimeCleanupRemovesTheStagingFolder) {
  test::TempDir t;
  OutputSet set(t.path());
  set.write("rapid/deep/x.mod", "x");
  set.write("plan.json", "p");
  ASSERT_TRUE(fs::exists(set.staging()));
  remove_pending_temp_files();  // what the SIGINT handler calls
  EXPECT_FALSE(fs::exists(set.staging()));
}

}  // namespace
}  // namespace cleanpath

namespace cleanpath {
namespace {
// keep_previous (segment's outputs joining a plan's folder): the other files of the previous set
// stay and stay listed, so a later full set still replaces them.
TEST(OutputSet, KeepPreviousAddsToTheSetWithoutRemovingTheRest) {
  test::TempDir t;
  const fs::path dir = t / "out";
  commit_set(dir, {{"plan.json", "1"}, {"rapid/cleanpath.mod", "m"}, {"slices.csv", "old"}});
  {
    OutputSet set(dir, /*keep_previous=*/true);
    set.write("slices.csv", "new");
    set.write("align.json", "{}");
    set.commit();
  }
  EXPECT_EQ(tree(dir), (std::vector<std::string>{".cleanpath-outputs", "align.json", "plan.json", "rapid/cleanpath.mod",
                                                 "slices.csv"}));
  EXPECT_EQ(test::read_bytes(dir / "slices.csv"), "new");
  EXPECT_EQ(test::read_bytes(dir / ".cleanpath-outputs"), "align.json\nplan.json\nrapid/cleanpath.mod\nslices.csv\n");
  commit_set(dir, {{"plan.json", "2"}});
  EXPECT_EQ(tree(dir), (std::vector<std::string>{".cleanpath-outputs", "plan.json"}));
}
}  // namespace
}  // namespace cleanpath
