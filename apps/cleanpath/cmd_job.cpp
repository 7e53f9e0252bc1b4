// cleanpath job: the job file itself. --print-default prints every key with its default and what it
// does; --check FILE validates a job file (and --set overrides) and prints the resolved job.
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
  out(job_to_yaml(load_job(a.job)));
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
