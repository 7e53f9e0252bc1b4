// cleanpath plan SCAN -o OUTDIR: the whole job (paper 2.1-2.3 and section 3) on a scan: preprocess,
// align, segment, plan, robot (with a calibration), verify; writes plan.json, trajectory.csv,
// report.html (+ surface.ply, preview.png) and, when the safety gate passes, the robot programs
// (OUTDIR/rapid, krl, urscript, csv). A plan that fails the gate exits 3 and writes no program unless
// --force, which writes it with the violations listed in its header (the first 50; plan.json has all).
#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cstdio>
#include <optional>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/time.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/log.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/job/plan_json.hpp"
#include "cleanpath/job/verdict.hpp"
#include "cleanpath/post/check.hpp"
#include "cleanpath/report/html.hpp"
#include "command.hpp"
#include "console.hpp"

namespace cleanpath::cli {
namespace {

struct PlanArgs {
  std::string scan, outdir;
  JobCli job;
  ReadCli read;
  bool print_default_job = false;
  bool no_timestamp = false;
  bool force = false;
};

std::string metrics_text(const JobResult& r) {
  const PlanMetrics& m = r.plan.metrics;
  std::string s;  // (the stage rows went out as the stages ended: StageConsole)
  s += fmt::format("{:<16}{} layers, {} passes, {} targets ({} cleaning)\n", "path", r.slices.layers.size(),
                   r.plan.layers.size(), m.targets, m.clean_targets);
  s += fmt::format("{:<16}centroid -> surface {:.2f} mm mean, {:.2f} mm max\n", "projection", m.mean_correction_mm,
                   m.max_correction_mm);
  s += fmt::format("{:<16}fit RMS {:.2f} mm, point spacing {:.2f} mm, scan gaps over {:.0f} mm unscanned\n", "surface model",
                   r.model ? r.model->fit_rms_mm() : 0.0, r.model ? r.model->spacing_mm() : 0.0,
                   r.model ? r.model->gap_threshold_mm() : 0.0);
  s += fmt::format("{:<16}{:.2f} % of the scanned area covered ({:.2f} % of the part, apex {:.1f} %), {:.2f} % overlap, "
                   "largest gap {:.1f} mm; standoff error max {:.3f} mm (rms {:.3f}), incidence max {:.2f} deg\n",
                   "coverage", 100 * r.coverage.coverage_fraction, 100 * r.coverage.part_coverage_fraction,
                   100 * r.apex_coverage, 100 * r.coverage.overlap_fraction, r.coverage.max_gap_mm,
                   r.coverage.standoff_error_mm.max, r.coverage.standoff_error_mm.rms, r.coverage.incidence_deg.max);
  if (r.touch_up.arcs > 0)
    s += fmt::format("{:<16}{} uncovered patch{} of >= {:.0f} mm2 cleaned by {} short arc{} ({:.2f} m laser-on{}): coverage "
                     "{:.2f} -> {:.2f} %\n",
                     "touch-up", r.touch_up.spots, r.touch_up.spots == 1 ? "" : "es", r.touch_up_min_mm2, r.touch_up.arcs,
                     r.touch_up.arcs == 1 ? "" : "s", r.touch_up.clean_length_mm / 1000,
                     r.touch_up_coverage.size() > 1 ? fmt::format(", {} rounds", r.touch_up_coverage.size()) : std::string(),
                     100 * r.coverage_before_touch_up, 100 * r.coverage.coverage_fraction);
  if (r.unscanned.area_m2 >= kReportedUnscannedM2)
    s += fmt::format("{:<16}{}: {}\n", "UNSCANNED", describe(r.unscanned),
                     r.unscanned_policy == UnscannedPolicy::skip     ? "NOT CLEANED (plan.unscanned = skip)"
                     : r.unscanned_policy == UnscannedPolicy::refuse ? "refused (plan.unscanned = refuse)"
                                                                     : "cleaned over the fitted model, NOT MEASURED");
  if (r.robot)
    s += fmt::format("{:<16}{}: {} region(s), {:.1f} % reachable, min |J5| {:.1f} deg, limit margin {:.1f} deg\n", "robot",
                     r.robot_setup.model, r.robot->ranges.size(), 100 * r.robot->reachable_fraction, r.robot->min_j5_deg,
                     r.robot->min_limit_margin_deg);
  if (r.robot) s += fmt::format("{:<16}{}\n", "cell", describe_cell(r));
  s += fmt::format("{:<16}TCP {:.2f} mm/s, covered {:.3f} m2, robot cycle {:.0f} s, cell cycle {:.0f} s ({:.1f} min, "
                   "region changes {:.0f} s), laser on {:.0f} s\n",
                   "process", r.plan.rates.tcp_speed_mm_s, m.covered_area_m2, m.cycle_time_s, m.cell_cycle_time_s,
                   m.cell_cycle_time_s / 60, m.region_change_s, m.clean_time_s);
  s += fmt::format("{:<16}{:.2f} m2/h cell rate, {:.2f} m2/h laser-on (ideal {:.2f} m2/h, paper measured 2.94 m2/h), "
                   "utilisation {:.0f} %\n",
                   "efficiency", m.efficiency_m2_per_h, m.laser_on_rate_m2_per_h, m.ideal_area_rate_m2_per_h,
                   100 * m.utilisation);
  for (const std::string& a : r.plan_advice) s += fmt::format("{:<16}{}\n", "advice", a);
  if (!r.nominal_placement.empty()) s += fmt::format("{:<16}{}\n", "robot frame", not_calibrated_line(r.nominal_placement));
  s += fmt::format("{:<16}{}\n", "safety", r.safety.summary());
  return s;
}


}  // namespace

/// The programs' header comment lines: version, job (the keys that differ from the defaults), scan,
/// date, metrics, the unscanned area and, when forced past the gate, the first 50 violations.
std::vector<std::string> program_header(const JobResult& r, const JobConfig& job, bool timestamp,
                                        const std::vector<std::string>& target_names) {
  std::vector<std::string> header = {fmt::format("cleanpath {}", CLEANPATH_VERSION)};
  if (!r.nominal_placement.empty()) header.push_back(not_calibrated_line(r.nominal_placement));  // robot.placement
  if (!job.source.empty()) header.push_back(fmt::format("job file: {}", job.source.string()));
  const auto changed = job_changes(job);
  if (changed.empty()) header.push_back("job: defaults");
  for (const auto& [key, value] : changed) header.push_back(fmt::format("job: {} = {}", key, value));
  header.push_back(fmt::format("scan: {}", r.scan_name));
  if (timestamp) header.push_back("date: " + utc_timestamp());
  const PlanMetrics& m = r.plan.metrics;
  header.push_back(fmt::format("robot {}, {} region(s), {} targets, covered {:.3f} m2, cell cycle {:.0f} s, {:.2f} m2/h "
                               "(laser-on {:.2f} m2/h)",
                               r.robot_setup.model, r.robot->ranges.size(), m.targets, m.covered_area_m2,
                               m.cell_cycle_time_s, m.efficiency_m2_per_h, m.laser_on_rate_m2_per_h));
  header.push_back("cell: " + describe_cell(r));
  header.push_back(fmt::format("coverage {:.2f} % of the scanned area, standoff error max {:.3f} mm, incidence max {:.2f} deg",
                               100 * r.coverage.coverage_fraction, r.coverage.standoff_error_mm.max,
                               r.coverage.incidence_deg.max));
  if (r.touch_up.arcs > 0)
    header.push_back(fmt::format("touch-up: {} arc{} over {} uncovered patch{} (coverage {:.2f} % before it)", r.touch_up.arcs,
                                 r.touch_up.arcs == 1 ? "" : "s", r.touch_up.spots, r.touch_up.spots == 1 ? "" : "es",
                                 100 * r.coverage_before_touch_up));
  if (r.unscanned.area_m2 >= kReportedUnscannedM2)
    header.push_back(fmt::format("{}: {}", r.unscanned_policy == UnscannedPolicy::revolve ? "NOT MEASURED" : "NOT CLEANED",
                                 describe(r.unscanned)));
  if (!r.safety.ok()) {
    // (The "WARNING: FORCED" line itself comes first in every file: Program::warning.)
    // The first violations (a program of thousands of comment lines helps nobody); all are in plan.json.
    for (const std::string& f : r.safety.plan_failures) header.push_back(fmt::format("WARNING: {}", f));
    constexpr std::size_t kListed = 50;
    for (std::size_t i = 0; i < r.safety.violations.size() && i < kListed; ++i) {
      const Violation& v = r.safety.violations[i];
      header.push_back(fmt::format("WARNING: target {} {}: {}", target_label(target_names, v.target), v.check, v.detail));
    }
    if (r.safety.violations.size() > kListed)
      header.push_back(fmt::format("WARNING: ... {} more violations in plan.json", r.safety.violations.size() - kListed));
  }
  return header;
}

/// Writes plan.json, trajectory.csv, the report and (gate permitting) the programs as one set
/// (core/file.hpp OutputSet): afterwards `dir` holds this run's outputs only, a refused run leaves
/// no program of an earlier run behind. Returns the exit code: 0, 3 when the safety gate failed
/// (no program), 4 when it failed and force wrote the programs. Shared with `demo`.
int write_plan_outputs(const JobResult& r, const JobConfig& job, const std::filesystem::path& dir, bool timestamp,
                       bool force) {
  OutputSet out(dir);
  const int code = stage_plan_outputs(r, job, out, timestamp, force);
  out.commit();
  print_gate_verdict(r, force);
  return code;
}

int stage_plan_outputs(const JobResult& r, const JobConfig& job, OutputSet& out, bool timestamp, bool force) {
  const std::filesystem::path& dir = out.dir();
  const Verdict verdict = job_verdict(r, force);
  const std::vector<std::string> names = program_target_names(r);
  // Everything is produced (and the programs checked) in memory before anything is written.
  std::optional<Program> prog;
  if (r.robot) {
    prog = build_program(*r.robot, r.robot_setup, tool_data(job), job.plan.travel_speed_mm_s,
                         program_header(r, job, timestamp, names));
    prog->zone_mm = job.output.zone_mm;
    prog->laser_signal = job.output.laser_signal;
    prog->laser_ready = job.output.laser_ready;
    prog->laser_output = job.output.krl_laser_out;
    prog->laser_ready_input = job.output.krl_laser_ready_in;
    prog->ur_laser_output = job.output.urscript_laser_out;
    prog->ur_laser_ready_input = job.output.urscript_laser_ready_in;
    if (verdict == Verdict::forced)
      prog->warning = fmt::format("WARNING: FORCED past a failed safety gate ({}); see plan.json", r.safety.summary());
    // robot.placement: a nominal cell; every file of every dialect says so (Program::warning).
    if (!r.nominal_placement.empty())
      prog->warning += (prog->warning.empty() ? "" : "; ") + not_calibrated_line(r.nominal_placement);
    check_target_names(r, *prog);
  }
  // Each dialect written and checked on its own (in parallel); a failed check is reported for the
  // first dialect in order, whatever finished first.
  const std::vector<std::string> dialects = programs_written(r, job, force);
  std::vector<std::pair<std::string, std::vector<PostFile>>> programs(dialects.size());
  std::vector<std::vector<ProgramProblem>> problems(dialects.size());
  tbb::parallel_for(std::size_t{0}, dialects.size(), [&](std::size_t k) {
    programs[k] = {dialects[k], post_program(*prog, dialects[k])};
    problems[k] = check_program(programs[k].second);
  });
  for (std::size_t k = 0; k < dialects.size(); ++k)
    if (!problems[k].empty())
      throw Error(dir / dialects[k],
                  fmt::format("generated program failed its own check: {}", format_problem(problems[k].front())));
  PlanJsonOptions po;
  po.timestamp = timestamp;
  po.version = CLEANPATH_VERSION;
  po.force = force;
  po.program = prog ? &*prog : nullptr;
  const nlohmann::json pj = plan_to_json(r, job, po);
  report::ReportCloud rc = report::make_report_cloud(r.part, r.slices);
  rc.coverage.assign(r.coverage.count.begin(), r.coverage.count.end());
  rc.standoff_mm = r.coverage.standoff_mm;

  out.write("plan.json", (job.output.plan_json_compact ? pj.dump() : pj.dump(1)) + "\n");
  out.write("trajectory.csv", trajectory_csv(r));
  report::ReportOptions ro;
  ro.write_cloud = job.output.surface_ply;
  report::write_report(out.path("plan.json"), pj, rc, ro);
  for (const auto& [d, files] : programs)
    for (const PostFile& f : files) out.write(std::filesystem::path(d) / f.name, f.content);
  return verdict == Verdict::refused ? kExitUnsafe : verdict == Verdict::forced ? kExitForced : kExitOk;
}

void print_gate_verdict(const JobResult& r, bool force) {
  const Verdict verdict = job_verdict(r, force);
  const std::vector<std::string> names = program_target_names(r);
  if (verdict != Verdict::pass) {
    std::string s = fmt::format("safety gate: {}\n", r.safety.summary());
    for (const std::string& f : r.safety.plan_failures) s += fmt::format("  {}\n", f);
    if (!r.safety.plan_failures.empty())
      for (const std::string& line : describe_largest(r.uncovered, kListedPatches)) s += fmt::format("  uncovered: {}\n", line);
    for (std::size_t i = 0; i < r.safety.violations.size() && i < 10; ++i) {
      const Violation& v = r.safety.violations[i];
      s += fmt::format("  target {} {}: {}\n", target_label(names, v.target), v.check, v.detail);
    }
    if (r.safety.violations.size() > 10) s += fmt::format("  ... {} more in plan.json\n", r.safety.violations.size() - 10);
    s += verdict == Verdict::forced ? "programs written anyway (--force), with the violations in their headers\n"
                                    : "no robot program written, none of an earlier run left in the folder (the report "
                                      "marks the failures; --force writes them anyway)\n";
    std::fputs(s.c_str(), stderr);  // even with -q: the user must know why there is no program
  }
}

namespace {

int run_plan(const PlanArgs& a) {
  // One way to print the default job (issue 19): `cleanpath job --print-default`.
  if (a.print_default_job) fail("plan: --print-default-job is gone; the default job is `cleanpath job --print-default`");
  if (a.scan.empty()) fail("plan: SCAN is required");
  if (a.outdir.empty()) fail("plan: -o OUTDIR is required");
  JobConfig job = load_job(a.job);
  validate(effective_plan_params(job));
  check_robot_frame(job);
  check_calibration_limit(job);  // before the scan is read (run_pipeline checks it again)
  // Locked, and nothing in the way of the outputs, before any work (held until after the commit).
  std::vector<InputFile> inputs = job_inputs(a.job, job);
  inputs.push_back({a.scan, "scan"});
  const OutputFolder folder(a.outdir, plan_output_names(job), inputs);
  const ReadOptions ro = to_read_options(a.read);
  if (ro.units) job.part_size.read_unit_mm = units_to_mm(*ro.units);
  StageConsole console;
  console.begin("read");
  auto t0 = std::chrono::steady_clock::now();
  const PointCloud scan = read_cloud(a.scan, ro);
  console.stage({"read", scan.size(), scan.size(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()});
  const JobResult r = naming_file(a.scan, [&] { return run_pipeline(scan, job, a.scan, console.events()); });
  console.idle();
  out(metrics_text(r));
  std::fflush(stdout);
  console.begin("write");
  t0 = std::chrono::steady_clock::now();
  const int code = write_plan_outputs(r, job, a.outdir, !a.no_timestamp, a.force);
  console.idle();
  console.line(fmt::format("{:<16}{:.2f} s", "write", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
  std::string wrote = "plan.json, trajectory.csv, report.html, preview.png";
  if (job.output.surface_ply) wrote += ", surface.ply";
  for (const auto& d : programs_written(r, job, a.force)) wrote += ", " + d + "/";
  out(fmt::format("wrote {}/: {}\n", a.outdir, wrote));
  return code;
}

const Register reg{{"plan", "Plan the cleaning of a scanned radome (paper 2.1-2.3): plan.json, report, robot programs",
                    [](CLI::App& app) {
                      auto a = std::make_shared<PlanArgs>();
                      app.add_option("SCAN", a->scan, "Scan file (ply, pcd, xyz/csv/pts, stl, obj)");
                      app.add_option("-o,--output", a->outdir, "Output folder");
                      add_job_options(app, a->job);
                      add_axis_option(app, a->job);
                      add_read_options(app, a->read);
                      // Gone (one way: `cleanpath job --print-default`); hidden, says so when given.
                      app.add_flag("--print-default-job", a->print_default_job)->group("");
                      app.add_flag("--no-timestamp", a->no_timestamp,
                                   "Leave the creation time out of plan.json and the programs (byte-identical reruns)");
                      app.add_flag("--force", a->force,
                                   "Write the robot programs even when the safety gate fails (violations in the header)");
                      return RunFn([a] { return run_plan(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
