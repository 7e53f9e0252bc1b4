#pragma once
// The CLI is thin: one file per subcommand, each registering itself here with a static
// `Register`. A subcommand's setup adds its options to its CLI11 App and returns the function that
// runs it (returning the exit code). Stages never see CLI11.

#include <CLI/CLI.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/job/config.hpp"

namespace cleanpath::cli {

/// Exit codes: 0 success, 2 bad input/usage (one line on stderr), 3 plan failed the safety gate.
inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 2;
inline constexpr int kExitUnsafe = 3;  ///< the safety gate failed: no robot program written
/// The safety gate failed and --force wrote the programs anyway: not 0, so that a script cannot
/// take a forced program for a passed one.
inline constexpr int kExitForced = 4;

struct GlobalOptions {
  int threads = 0;  ///< 0 = all cores
  bool quiet = false;
  bool verbose = false;
  std::uint64_t max_points = kDefaultMaxPoints;  ///< --max-points: refuse larger inputs (ReadOptions)
};
GlobalOptions& globals();

using RunFn = std::function<int()>;
struct CommandSpec {
  std::string name;
  std::string summary;
  std::function<RunFn(CLI::App&)> setup;
};

std::vector<CommandSpec>& registry();
struct Register {
  explicit Register(CommandSpec spec) { registry().push_back(std::move(spec)); }
};

/// Options every command that reads a scan takes: --format --units --columns --sample-density
/// --sample-points. Bind with add_read_options(), convert with to_read_options().
struct ReadCli {
  std::string format;
  std::string units;
  std::string columns;
  double sample_density = 0.0;
  std::size_t sample_points = 0;
  std::uint64_t seed = 1;
};
void add_read_options(CLI::App& app, ReadCli& r);
ReadOptions to_read_options(const ReadCli& r);

/// The job options of every command that runs stages: -c job.yaml and repeatable --set key=value.
struct JobCli {
  std::string file;
  std::vector<std::string> sets;
  std::string axis;  ///< --axis (commands that align a scan): align.axis, before the --set overrides
};
void add_job_options(CLI::App& app, JobCli& j);
/// --axis x|y|z|"ax,ay,az"|auto|paper: the short form of --set align.axis=... (what align's error
/// messages suggest), for the commands that align a scan.
void add_axis_option(CLI::App& app, JobCli& j);
/// The defaults, then the file (if given), then --axis, then each --set in order.
JobConfig load_job(const JobCli& j);

/// Runs `f()`; an Error that names no file (a stage's message about its data) is rethrown naming
/// `file`, the input the data came from, so the CLI's one line says which file is at fault.
template <typename F>
decltype(auto) naming_file(const std::string& file, F&& f) {
  try {
    return f();
  } catch (const Error& e) {
    if (!e.file().empty()) throw;
    throw Error(file, e.message(), e.location());
  }
}
}  // namespace cleanpath::cli
#include "cleanpath/core/file.hpp"
#include "cleanpath/job/pipeline.hpp"
namespace cleanpath::cli {
/// plan.json, trajectory.csv, report and (safety gate permitting, or force) the robot programs into
/// dir (cmd_plan.cpp). Returns 0, kExitUnsafe (3) when the gate failed without force, kExitForced (4)
/// when it failed and force wrote the programs anyway.
int write_plan_outputs(const JobResult& result, const JobConfig& job, const std::filesystem::path& dir, bool timestamp,
                       bool force);
/// The same outputs staged into `set` (a caller's set that holds more, e.g. demo's; the caller
/// commits it and then calls print_gate_verdict). Returns what write_plan_outputs returns.
int stage_plan_outputs(const JobResult& result, const JobConfig& job, OutputSet& set, bool timestamp, bool force);
/// The safety gate's failures on stderr (nothing when it passed).
void print_gate_verdict(const JobResult& result, bool force);
/// What write_plan_outputs may write into its folder (for OutputFolder: "rapid/" is a folder).
inline std::vector<std::string> plan_output_names(const JobConfig& job) {
  std::vector<std::string> n = {"plan.json", "trajectory.csv", "report.html", "preview.png", "surface.ply"};
  for (const std::string& d : job.output.formats) n.push_back(d + "/");
  return n;
}
/// A job-running command's inputs besides its scan: the job file and the calibration file.
inline std::vector<InputFile> job_inputs(const JobCli& cli, const JobConfig& job) {
  std::vector<InputFile> in;
  if (!cli.file.empty()) in.push_back({cli.file, "job file"});
  if (!job.robot.calibration_source.empty() && job.robot.calibration_source != "inline")
    in.push_back({job.robot.calibration_source, "calibration file"});
  if (job.robot.placement) in.push_back({job.robot.placement_source, "placement file"});
  return in;
}

/// Print to stdout unless -q.
void out(const std::string& text);

}  // namespace cleanpath::cli
