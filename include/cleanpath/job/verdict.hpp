#pragma once
// The verdict of a planned job (issue 14): did the safety gate pass, which robot programs are
// written, what each violation's target is called in the program, and the part turns an operator
// makes between regions. plan.json carries it (docs/plan-schema.md: verdict, programs, turns,
// safety.violations[].target_name), report.html opens with it, the CLI prints it.
#include <string>
#include <vector>

#include "cleanpath/job/config.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/post/program.hpp"

namespace cleanpath {

enum class Verdict {
  pass,     ///< the safety gate passed
  refused,  ///< the gate failed: no program written (exit 3)
  forced,   ///< the gate failed and --force wrote the programs anyway
};
/// "pass", "refused", "forced".
const char* verdict_name(Verdict v);
Verdict job_verdict(const JobResult& result, bool force);

/// The program folders (output.formats) a run writes: all of them when there is a robot stage (a
/// calibration) and the gate passed or `force`; none otherwise.
std::vector<std::string> programs_written(const JobResult& result, const JobConfig& job, bool force);

/// For every target of the plan (plan.json's index), its name in the robot program as RAPID
/// declares it (rapid_target_name): routines are the regions that hold targets, in region order
/// (robot/regions.hpp build_program), and a target's index is its place among its region's
/// targets. Without a robot stage every target is in routine 1. A target in no region (none
/// when the robot stage ran) gets an empty name.
std::vector<std::string> program_target_names(const JobResult& result);

/// names[target], or "#<index> (in no routine)" for a target no routine holds.
std::string target_label(const std::vector<std::string>& names, std::size_t target);

/// Throws Error when `program` does not group the plan's targets as program_target_names() assumes
/// (one routine per non-empty region, in order, with that region's targets): the names would
/// point an operator at the wrong target.
void check_target_names(const JobResult& result, const Program& program);

/// One part turn the program asks for before running a routine (robot/regions: the part is
/// turned about its axis between angular regions).
struct TurnStep {
  std::string routine;  ///< e.g. "region_2"
  double turn_deg = 0;  ///< absolute: the part's angle from its position at calibration (mark at 0 deg)
  bool turntable = false;  ///< the program's turntable drives it
  std::string instruction;  ///< the operator's instruction as the program words it
};
/// The turns of `program`, one per routine (turn_deg 0 where nothing turns).
std::vector<TurnStep> turn_steps(const Program& program);

}  // namespace cleanpath
