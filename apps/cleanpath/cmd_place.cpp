// cleanpath place SCAN -o placement.yaml: where to put the part in front of the robot (issue 18).
// Runs the job's geometry stages (no robot frame), searches the placement (robot/placement.hpp:
// distance, height, turn of the part about its axis, for full reach with the fewest regions, the
// best margins and the shortest cycle) and writes the best as placement.yaml, for
// `plan --set robot.placement=placement.yaml` (a nominal cell: its outputs say NOT CALIBRATED).
#include <fmt/format.h>

#include <algorithm>
#include <optional>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/log.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/verify/validation.hpp"
#include "cleanpath/robot/placement.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct PlaceArgs {
  std::string scan, output;
  JobCli job;
  ReadCli read;
  PlacementParams params;
  int shown = 5;
};

std::string candidate_line(std::size_t rank, const PlacementCandidate& c) {
  const char* level = c.level == PlacementLevel::verified      ? "verified"
                      : c.level == PlacementLevel::path_screen ? "path-screened"
                                                               : "screened";
  return fmt::format("{:>3}  {:>7.0f} {:>6.0f} {:>7.1f} {:>4.0f}  {:>3}  {:>7.2f} % {:>6.1f} {:>6.1f}  {:>5} {:>11}  {}\n", rank,
                     c.placement.distance_mm, c.placement.height_mm, c.placement.psi_deg, c.placement.azimuth_deg,
                     c.regions > 0 ? fmt::format("{}", c.regions) : std::string("-"), 100 * c.reachable_fraction,
                     c.min_j5_deg, c.min_limit_margin_deg, c.laser_on_jumps,
                     c.verified() ? fmt::format("{:.0f}/{:.0f}", c.cycle_manual_s, c.cycle_turntable_s) : std::string("-"),
                     level);
}

int run_place(PlaceArgs a) {
  if (a.scan.empty()) fail("place: SCAN is required");
  if (a.output.empty()) fail("place: -o placement.yaml is required");
  JobConfig job = load_job(a.job);
  validate(effective_plan_params(job));
  // The search puts the part itself: a calibration or an earlier placement in the job is not used.
  if (job.robot.scan_to_robot || job.robot.placement)
    log::info("place: robot.calibration / robot.placement of the job are ignored (the search places the part)");
  job.robot.scan_to_robot.reset();
  job.robot.calibration_rms_mm.reset();
  job.robot.calibration_source.clear();
  job.robot.placement.reset();
  job.robot.placement_source.clear();
  const ReadOptions ro = to_read_options(a.read);
  if (ro.units) job.part_size.read_unit_mm = units_to_mm(*ro.units);
  const PointCloud scan = read_cloud(a.scan, ro);
  const JobResult r = naming_file(a.scan, [&] { return run_pipeline(scan, job, a.scan); });

  PlacementInputs in;
  in.plan = &r.plan;
  in.part = &r.part;
  in.index = r.index.get();
  in.slices = &r.slices;
  in.plan_params = effective_plan_params(job);
  in.plan_params.model = r.model.get();
  const RobotSetup base = robot_setup(job, r.frame);
  PlacementParams p = a.params;
  p.travel_speed_mm_s = job.plan.travel_speed_mm_s;
  p.turn_time_s = job.robot.turn_time_s;
  p.turntable = job.robot.turntable;
  const PlacementResult res = naming_file(a.scan, [&] { return search_placement(in, base, p); });

  std::string s = fmt::format(
      "place           {} placements screened on {} of {} targets, {} path-screened, {} verified with the region planner, {:.1f} s\n"
      "                robot {}, tool {}, ranked: full reach, a {} deg limit margin, fewest regions, margins, cycle ({})\n",
      res.screened, res.sampled_targets, r.plan.path.targets.size(), res.path_screened,
      std::count_if(res.candidates.begin(), res.candidates.end(), [](const auto& c) { return c.verified(); }), res.seconds,
      base.model,
      job.tool.tcp_mm ? "tool.tcp" : fmt::format("mount tilt {} deg", job.tool.mount_tilt_deg), p.min_margin_deg,
      job.robot.turntable ? fmt::format("turntable, {} s a turn", p.turntable_turn_s)
                          : fmt::format("manual turns, robot.turn_time_s {} s", p.turn_time_s));
  s += "  #  dist_mm  z0_mm psi_deg   az  reg    reach    |J5| margin  jumps     cycle_s  (jumps: laser-on; cycle: manual/turntable)\n";
  for (std::size_t i = 0; i < res.candidates.size() && i < static_cast<std::size_t>(a.shown); ++i)
    s += candidate_line(i + 1, res.candidates[i]);
  for (const std::string& n : res.notes) s += fmt::format("note            {}\n", n);
  if (res.candidates.empty() || !res.candidates.front().full_reach() || !res.candidates.front().verified()) {
    out(s);
    fail(a.scan, "no placement searched reaches every target (nothing written): widen the search (--distance-max, "
                 "--height-min ...), allow more regions (robot.max_regions) or change the tool (tool.mount_tilt_deg)");
  }
  // The oracle: the whole job planned with the placement (touch-up arcs included), the first of the
  // verified candidates that reaches every target with no laser-on jump is written, with its figures.
  std::optional<PlacementCandidate> chosen;
  for (const PlacementCandidate& c : res.candidates) {
    if (!c.verified() || !c.full_reach()) continue;
    JobConfig check = job;
    check.robot.placement = c.part_to_robot;
    check.robot.placement_source = a.output;
    const JobResult pr = naming_file(a.scan, [&] { return run_pipeline(scan, check, a.scan); });
    if (!pr.robot) continue;
    const RegionsResult& rb = *pr.robot;
    // The robot's part of the safety gate must pass too: no target out of reach, limits, joint
    // steps or workspace, and every joint move of the cell (home, region changes) clear of the part.
    std::string robot_failure;
    for (const Violation& v : pr.safety.violations)
      if (v.check == "reach" || v.check == "limits" || v.check == "joint_step" || v.check == "workspace") {
        robot_failure = fmt::format("target {} {}: {}", v.target, v.check, v.detail);
        break;
      }
    for (const std::string& f : pr.safety.plan_failures)
      if (robot_failure.empty() && f.rfind("joint move ", 0) == 0) robot_failure = f;
    if (!robot_failure.empty() && rb.reachable_fraction >= 1.0 && rb.laser_on_jumps == 0) {
      s += fmt::format("note            d {:.0f} mm, z0 {:.0f} mm, psi {:.1f} deg: the safety gate refuses the cell ({}); next "
                       "candidate\n",
                       c.placement.distance_mm, c.placement.height_mm, c.placement.psi_deg, robot_failure);
      continue;
    }
    if (rb.reachable_fraction < 1.0 || rb.laser_on_jumps > 0) {
      s += fmt::format("note            d {:.0f} mm, z0 {:.0f} mm, psi {:.1f} deg: the whole plan (touch-up included) reaches "
                       "{:.2f} % with {} laser-on jumps; next candidate\n",
                       c.placement.distance_mm, c.placement.height_mm, c.placement.psi_deg, 100 * rb.reachable_fraction,
                       rb.laser_on_jumps);
      continue;
    }
    PlacementCandidate w = c;
    const int changes = static_cast<int>(rb.ranges.size()) - 1;
    w.regions = static_cast<int>(rb.ranges.size());
    w.reachable_fraction = rb.reachable_fraction;
    w.min_j5_deg = rb.min_j5_deg;
    w.min_limit_margin_deg = rb.min_limit_margin_deg;
    w.jumps = rb.jumps;
    w.laser_on_jumps = rb.laser_on_jumps;
    w.robot_cycle_s = pr.plan.metrics.cycle_time_s;
    w.cycle_manual_s = pr.plan.metrics.cell_cycle_time_s;
    w.cycle_turntable_s = w.cycle_manual_s - changes * (p.turn_time_s - p.turntable_turn_s);
    if (job.robot.turntable) {
      // Planned with the turntable: its cycle is the plan's own (robot/regions.hpp cell_moves).
      w.cycle_turntable_s = pr.plan.metrics.cell_cycle_time_s;
      w.cycle_manual_s = w.cycle_turntable_s + changes * (p.turn_time_s - p.turntable_turn_s);
    }
    chosen = w;
    break;
  }
  if (!chosen) {
    out(s);
    fail(a.scan, "no verified placement reaches every target once the whole job is planned with it (nothing written); "
                 "try --verify with more candidates or widen the search");
  }
  const PlacementCandidate& best = *chosen;
  write_file_atomic(a.output, placement_to_yaml(best, p, base.model));
  const int changes = best.regions - 1;
  s += fmt::format(
      "best            part base centre {:.0f} mm from axis 1 (azimuth {:.0f} deg), base at z {:.0f} mm, turned {:.1f} deg: "
      "{} region(s), min |J5| {:.1f} deg, limit margin {:.1f} deg (the whole job planned with it); cell cycle {:.0f} s "
      "with manual turns ({} x {} s), {:.0f} s with a turntable\n",
      best.placement.distance_mm, best.placement.azimuth_deg, best.placement.height_mm, best.placement.psi_deg, best.regions,
      best.min_j5_deg, best.min_limit_margin_deg, best.cycle_manual_s, changes, p.turn_time_s, best.cycle_turntable_s);
  s += fmt::format("wrote {} (plan with --set robot.placement={}: a nominal cell, NOT CALIBRATED)\n", a.output, a.output);
  out(s);
  return kExitOk;
}

const Register reg{{"place", "Search the part's placement in front of the robot (full reach, fewest regions): placement.yaml",
                    [](CLI::App& app) {
                      auto a = std::make_shared<PlaceArgs>();
                      app.add_option("SCAN", a->scan, "Scan file (ply, pcd, xyz/csv/pts, stl, obj)");
                      app.add_option("-o,--output", a->output, "The placement YAML to write (for robot.placement)");
                      add_job_options(app, a->job);
                      add_read_options(app, a->read);
                      PlacementParams& p = a->params;
                      app.add_option("--distance-min", p.distance_min_mm, "Nearest part base centre from axis 1 (mm)");
                      app.add_option("--distance-max", p.distance_max_mm, "Farthest (mm)");
                      app.add_option("--distance-step", p.distance_step_mm, "Grid step of the distance (mm)");
                      app.add_option("--height-min", p.height_min_mm, "Lowest base plane in the robot frame (mm)");
                      app.add_option("--height-max", p.height_max_mm, "Highest (mm)");
                      app.add_option("--height-step", p.height_step_mm, "Grid step of the height (mm)");
                      app.add_option("--psi-step", p.psi_step_deg, "Grid step of the part's turn about its axis (deg)");
                      app.add_option("--azimuth", p.azimuths_deg, "Directions of the part from the robot (deg, repeatable)")
                          ->take_all();
                      app.add_option("--sample", p.sample_targets, "Targets screened per placement (0: all)");
                      app.add_option("--path-screen", p.path_screen_top,
                                     "Best screened placements checked with the reachability programme")
                          ->check(CLI::Range(1, 500));
                      app.add_option("--min-margin", p.min_margin_deg,
                                     "Joint-limit margin (deg) below which a placement ranks after those keeping it")
                          ->check(CLI::Range(0.0, 90.0));
                      app.add_option("--verify", p.verify_top, "Best screened placements verified with the region planner")
                          ->check(CLI::Range(1, 50));
                      app.add_option("--turntable-turn", p.turntable_turn_s, "A turntable's turn between regions (s), for the cycle")
                          ->check(CLI::NonNegativeNumber);
                      app.add_option("--show", a->shown, "Candidates listed")->check(CLI::Range(1, 20));
                      return RunFn([a] { return run_place(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
