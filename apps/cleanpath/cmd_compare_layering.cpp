// cleanpath compare-layering SCAN: the paper's height layers (dh = h cos theta), the adaptive ones
// (equal slant height) and the focus layering (rings spaced by the line's in-focus reach, issue 16),
// on the same scan and job, side by side: layers, slices, coverage, apex coverage, overlap, cycle
// time, laser-on rate and cell efficiency. Shows what each buys (or costs) on this part, without the
// touch-up pass (plan/touch_up.hpp), which would clean what a layering misses and hide it.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct CompareArgs {
  std::string scan;
  JobCli job;
  ReadCli read;
  bool json = false;
};

int run_compare(const CompareArgs& a) {
  JobConfig job = load_job(a.job);
  job.robot.scan_to_robot.reset();  // geometry only: no reachability
  const PointCloud scan = read_cloud(a.scan, to_read_options(a.read));
  nlohmann::json j = nlohmann::json::array();
  job.safety.min_coverage = 0;  // every layering is compared, whatever the gate would say
  job.plan.touch_up = false;     // each layering's own figures: the touch-up pass would hide what it misses
  std::string s = fmt::format("{:<10}{:>7}{:>8}{:>10}{:>8}{:>10}{:>10}{:>11}{:>10}{:>10}{:>10}\n", "layering", "layers",
                              "slices", "coverage", "apex", "overlap", "gap mm", "cycle min", "on m2/h", "m2/h", "incid.");
  for (Layering l : {Layering::paper, Layering::adaptive, Layering::focus}) {
    job.segment.layering = l;
    const JobResult r = run_pipeline(scan, job, a.scan);
    const PlanMetrics& m = r.plan.metrics;
    s += fmt::format("{:<10}{:>7}{:>8}{:>9.2f}%{:>7.1f}%{:>9.2f}%{:>10.1f}{:>11.1f}{:>10.2f}{:>10.2f}{:>10.2f}\n",
                     layering_name(l), r.slices.layers.size(), r.slices.slices.size(), 100 * r.coverage.coverage_fraction,
                     100 * r.apex_coverage, 100 * r.coverage.overlap_fraction, r.coverage.max_gap_mm, m.cycle_time_s / 60,
                     m.laser_on_rate_m2_per_h, m.efficiency_m2_per_h, r.coverage.incidence_deg.max);
    j.push_back({{"layering", layering_name(l)},
                 {"layers", r.slices.layers.size()},
                 {"slices", r.slices.slices.size()},
                 {"apex_coverage", r.apex_coverage},
                 {"laser_on_rate_m2_per_h", m.laser_on_rate_m2_per_h},
                 {"coverage_fraction", r.coverage.coverage_fraction},
                 {"overlap_fraction", r.coverage.overlap_fraction},
                 {"max_gap_mm", r.coverage.max_gap_mm},
                 {"cycle_time_s", m.cycle_time_s},
                 {"efficiency_m2_per_h", m.efficiency_m2_per_h},
                 {"surface_area_m2", m.surface_area_m2},
                 {"incidence_deg_max", r.coverage.incidence_deg.max}});
  }
  s += "(touch-up pass off: each layering's own coverage; `cleanpath plan` adds the touch-up pass, plan.touch_up)\n";
  out(a.json ? j.dump(1) + "\n" : s);
  return kExitOk;
}

const Register reg{{"compare-layering", "Paper, adaptive and focus height layers on the same scan: coverage, apex, overlap, cycle time, m2/h",
                    [](CLI::App& app) {
                      auto a = std::make_shared<CompareArgs>();
                      app.add_option("SCAN", a->scan, "Scan file")->required();
                      add_job_options(app, a->job);
                      add_axis_option(app, a->job);
                      add_read_options(app, a->read);
                      app.add_flag("--json", a->json, "Print JSON");
                      return RunFn([a] { return run_compare(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
