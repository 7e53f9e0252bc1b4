// check-program knows the cell (issue 18): external axes (eax_a, ActUnit, coordinated work
// objects), MoveAbsJ to jointtargets, the laser-off system module and its SYS.cfg fragment. Each
// check is shown to catch the mistake it is for, on a program our writer produced.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "cleanpath/post/check.hpp"
#include "cleanpath/post/rapid.hpp"
#include "post/program_fixture.hpp"

namespace cleanpath {
namespace {

std::vector<PostFile> turntable_program() {
  Program p = test::fixture_program();
  p.turntable.present = true;
  for (auto& rt : p.routines)
    for (auto& t : rt.targets) t.table_deg = rt.turn_deg;
  return write_rapid(p);
}

std::string problems_of(const std::vector<PostFile>& files) {
  std::string s;
  for (const ProgramProblem& p : check_program(files)) s += format_problem(p) + "\n";
  return s;
}

void replace_once(std::string& s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  s.replace(at, from.size(), to);
}

TEST(CheckCell, TheWrittenTurntableProgramPasses) {
  const auto files = turntable_program();
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(problems_of(files), "");
}

TEST(CheckCell, ATargetWithoutTheTableAngleIsCaught) {
  auto files = turntable_program();
  // One robtarget loses its eax_a: with the work object on the table the controller cannot place it.
  replace_once(files[0].content, "],[120.0000,9E9,9E9,9E9,9E9,9E9]];", "],[9E9,9E9,9E9,9E9,9E9,9E9]];");
  EXPECT_NE(problems_of(files).find("has no external axis position (eax_a 9E9) but the work object is moved by unit STN1"),
            std::string::npos)
      << problems_of(files);
  // The same for a home jointtarget (no work object there: the program drives the axis elsewhere).
  files = turntable_program();
  replace_once(files[0].content, "60.0000,0.0000],[0.0000,9E9", "60.0000,0.0000],[9E9,9E9");
  EXPECT_NE(problems_of(files).find("has no external axis position (eax_a 9E9) but the program drives one"),
            std::string::npos)
      << problems_of(files);
}

TEST(CheckCell, AnExternalAxisWithoutActUnitAndAMovedWorkObjectWithUfprogTrueAreCaught) {
  auto files = turntable_program();
  replace_once(files[0].content, "    ActUnit STN1;\n", "");
  EXPECT_NE(problems_of(files).find("never activates a mechanical unit (ActUnit)"), std::string::npos) << problems_of(files);
  files = turntable_program();
  replace_once(files[0].content, "[FALSE,FALSE,\"STN1\"", "[FALSE,TRUE,\"STN1\"");
  EXPECT_NE(problems_of(files).find("ufmec names a unit but ufprog is TRUE"), std::string::npos) << problems_of(files);
}

TEST(CheckCell, MoveAbsJNeedsAJointtarget) {
  auto files = turntable_program();
  // A robtarget where the jointtarget belongs (argument types are checked).
  replace_once(files[0].content, "    MoveAbsJ jHome_0, ", "    MoveAbsJ p1_1, ");
  EXPECT_NE(problems_of(files).find("MoveAbsJ argument 1 (ToJointPos) is 'p1_1', a robtarget, not a jointtarget"),
            std::string::npos)
      << problems_of(files);
  files = turntable_program();
  replace_once(files[0].content, "CONST jointtarget jHome_0 := [[0.0000,-20.0000,20.0000,0.0000,60.0000,0.0000],",
               "CONST jointtarget jHome_0 := [[0.0000,-20.0000,20.0000,60.0000,0.0000],");
  EXPECT_NE(problems_of(files).find("robax"), std::string::npos) << problems_of(files);
}

TEST(CheckCell, TheCfgFragmentMustNameTheLaserOffRoutineOnKnownShelves) {
  auto files = turntable_program();
  ASSERT_EQ(files[2].name, "cleanpath_SYS.cfg");
  // Alone (no modules to cross-check) and with them, the written fragment passes.
  EXPECT_TRUE(check_program({files[2]}).empty());
  // A misspelt routine: the hook would call nothing on a stop.
  auto bad = files;
  replace_once(bad[2].content, "-Routine \"cleanpath_laser_off\" -Shelf \"STOP\"", "-Routine \"cleanpath_laseroff\" -Shelf \"STOP\"");
  EXPECT_NE(problems_of(bad).find("event routine 'cleanpath_laseroff' is not a PROC of the RAPID files checked with it"),
            std::string::npos)
      << problems_of(bad);
  bad = files;
  replace_once(bad[2].content, "-Shelf \"QSTOP\"", "-Shelf \"QUICKSTOP\"");
  EXPECT_NE(problems_of(bad).find("-Shelf \"QUICKSTOP\" is not an event"), std::string::npos) << problems_of(bad);
  bad = files;
  replace_once(bad[2].content, "-ModName \"cleanpath_laser\"", "-ModName \"cleanpath_lasers\"");
  EXPECT_NE(problems_of(bad).find("module 'cleanpath_lasers' is not among the RAPID files"), std::string::npos)
      << problems_of(bad);
  bad = files;
  replace_once(bad[2].content, "SYS:CFG_1.0:6:0::\n", "");
  EXPECT_NE(problems_of(bad).find("starts with its header"), std::string::npos) << problems_of(bad);
  bad = files;
  replace_once(bad[2].content, " -Task \"T_ROB1\"\n\n      -Routine", "\n\n      -Routine");
  EXPECT_NE(problems_of(bad).find("CAB_EXEC_HOOKS row without -Task"), std::string::npos) << problems_of(bad);
}

}  // namespace
}  // namespace cleanpath
