// cleanpath job: the job file itself. --print-default prints every key with its default and what it
// does; --check FILE validates a job file (and --set overrides) and prints the resolved job.
#include <filesystem>
#include <system_error>

#include "cleanpath/core/error.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct JobArgs {
  bool print_default = false;
  JobCli job;
};

int run_job(const JobArgs& a) {
  if (a.print_default && (!a.job.file.empty() || !a.job.sets.empty()))
    fail("job: --print-default takes no -c or --set");
  if (a.print_default || (a.job.file.empty() && a.job.sets.empty())) {
    out(job_to_yaml(JobConfig{}));
    return kExitOk;
  }
  JobConfig job = load_job(a.job);
  // A relative calibration path in a job file is relative to that file (sub/job.yaml's "calib.yaml"
  // is sub/calib.yaml): the printed job names it absolutely, so it loads wherever it is saved.
  if (job.robot.scan_to_robot && job.robot.calibration_source != "inline" && !job.robot.calibration_source.empty()) {
    std::error_code ec;
    const std::filesystem::path abs = std::filesystem::absolute(job.robot.calibration_source, ec);
    if (!ec) job.robot.calibration_source = abs.lexically_normal().string();
  }
  if (job.robot.placement) {  // the same for robot.placement
    std::error_code ec;
    const std::filesystem::path abs = std::filesystem::absolute(job.robot.placement_source, ec);
    if (!ec) job.robot.placement_source = abs.lexically_normal().string();
  }
  out(job_to_yaml(job));
  return kExitOk;
}

const Register reg{{"job", "Print the default job file, or check a job file (-c) and print it resolved",
                    [](CLI::App& app) {
                      auto a = std::make_shared<JobArgs>();
                      app.add_flag("--print-default", a->print_default, "Print every key with its default");
                      add_job_options(app, a->job);
                      return RunFn([a] { return run_job(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
