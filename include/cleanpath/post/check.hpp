#pragma once
// Our own syntax and semantic check of a generated robot program (`cleanpath check-program`). It
// is not a controller: it checks what our writers rely on and what a controller would reject or,
// worse, run wrongly.
//
// RAPID (.mod, .modx): one MODULE/ENDMODULE; PROC/FUNC/TRAP, IF, FOR, WHILE, TEST balanced; data
// declarations before the routines (and inside a routine before its statements); argument count
// and types of MoveL/MoveJ/MoveC/TriggL/TriggJ/TriggIO (so a swapped speed and zone is caught);
// every referenced robtarget, speeddata, zonedata, tooldata, wobjdata, triggdata and routine
// declared (in any of the files checked together, or predefined: v5..vmax, z0..z200, fine,
// tool0, wobj0); quaternions of robtargets, tooldata and wobjdata unit within 1e-6 as printed;
// identifiers <= 32 characters; finite numbers; <= 5000 lines a module; no SetDO/Set/Reset/
// PulseDO right after a fly-by move (the output would switch ahead of the robot); trailing newline.
// KRL (.src, .dat): DEF/END, DEFFCT/ENDFCT, DEFDAT/ENDDAT and control blocks balanced; DECL before
// the first statement; every LIN/PTP target and called DEF declared; TRIGGER followed by a motion;
// no bare $OUT after an approximated motion; identifiers <= 24 characters; finite numbers.
// URScript (.script): def/if/while/thread balanced with end; movel(pose, a=, v=, r=) form; finite
// numbers. CSV (.csv): header with x,y,z,qw,qx,qy,qz; column count; finite; unit quaternions.
// RAPID also: jointtarget values; MoveAbsJ; ActUnit/DeactUnit; a work object moved by a unit
// (ufmec) has ufprog FALSE; when any target sets an external axis (eax_a), every target the
// program moves to sets it (an active axis without a position is an error on the controller) and
// a unit is activated (ActUnit). System modules (.sys) are RAPID. SYS.cfg fragments (.cfg): the
// header, CAB_EXEC_HOOKS rows naming a PROC of the RAPID files checked with it on a known shelf,
// CAB_TASK_MODULES rows naming one of those modules.
// Every dialect: the file ends with a newline.
#include <filesystem>
#include <string>
#include <vector>

#include "cleanpath/post/program.hpp"

namespace cleanpath {

struct ProgramProblem {
  std::string file;
  int line = 0;  ///< 1-based; 0 when it concerns the whole file
  std::string message;
};
/// "FILE:LINE: message".
std::string format_problem(const ProgramProblem& p);

struct CheckProgramParams {
  std::size_t max_module_lines = 5000;  ///< RAPID
  double quaternion_tolerance = 1e-6;
};

/// "rapid" | "krl" | "urscript" | "csv" from the extension; throws Error naming the file otherwise.
std::string program_dialect(const std::filesystem::path& file);

/// Checks files in memory (PostFile::name carries the extension). RAPID modules given together
/// are one task: a name declared in one is visible in the others; likewise KRL files. Problems are
/// in file order, then line order. Throws Error for a file of unknown dialect.
std::vector<ProgramProblem> check_program(const std::vector<PostFile>& files,
                                          const CheckProgramParams& params = {});
/// Reads and checks files on disk; throws Error naming a file that cannot be read.
std::vector<ProgramProblem> check_program_files(const std::vector<std::filesystem::path>& files,
                                                const CheckProgramParams& params = {});

}  // namespace cleanpath
