// cleanpath demo [-o DIR]: the whole job on the built-in sample radome. It synthesises a scan with
// known ground truth (a tangent-ogive radome seen from four scanner stations, with noise, outliers,
// two holes and a random pose), runs every stage that exists, writes each stage's output, and
// checks the result against the truth it knows.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <utility>
#include <numbers>

#include "cleanpath/align/align.hpp"
#include "cleanpath/cloud/io.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/random.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/job/verdict.hpp"
#include "cleanpath/robot/calibration.hpp"
#include "cleanpath/preprocess/preprocess.hpp"
#include "cleanpath/segment/segment.hpp"
#include "cleanpath/segment/slices_io.hpp"
#include "command.hpp"
#include "console.hpp"

namespace cleanpath::cli {
namespace {
namespace fs = std::filesystem;

struct DemoArgs {
  std::string out_dir = "out/demo";
  std::size_t points = 600000;
  std::uint64_t seed = 1;
  JobCli job;
  bool timestamp = true;
  double cell_x_mm = 2200;
  bool manual_turns = false;  ///< the sample cell without its turntable: the operator turns the part
};

/// The built-in sample radome: a fighter-nose-sized tangent ogive, 1200 mm long, 900 mm at the base.
SynthParams sample_radome(const DemoArgs& a) {
  SynthParams p;
  p.shape.kind = RadomeShapeKind::tangent_ogive;
  p.shape.length_mm = 1200;
  p.shape.diameter_mm = 900;
  p.points = a.points;
  p.views = 4;
  p.noise_mm = 0.3;
  p.outliers = 0.01;
  p.holes = 2;
  p.pose = "random";
  p.seed = a.seed;
  return p;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int run_demo(const DemoArgs& a) {
  const JobConfig job = load_job(a.job);
  const fs::path dir = a.out_dir;
  // The folder is one set of outputs (core/file.hpp OutputSet): the scan, every stage's output and
  // the plan's replace the previous run's as a whole, on commit at the end. Locked and checked first.
  std::vector<std::string> names = {"scan.ply",    "scan.truth.json", "calib_pairs.csv", "calib.yaml",
                                    "filtered.ply", "align.json",      "aligned.ply",     "slices.ply",
                                    "slices.csv",   "unfolded.png",    "summary.txt"};
  for (const std::string& n : plan_output_names(job)) names.push_back(n);
  const OutputFolder folder(dir, names, job_inputs(a.job, job));
  OutputSet set(dir);
  std::string s;
  StageConsole console;  // each line printed (and flushed) as its step ends
  auto say = [&](const std::string& line) {
    console.line(line);
    s += line + "\n";
  };
  // A stage line with its run time: the time goes to the console, and into summary.txt only with
  // timestamps on (--no-timestamp promises byte-identical reruns).
  auto say_timed = [&](const std::string& line, double seconds) {
    const std::string timed = fmt::format("{}  {:>6.2f} s", line, seconds);
    console.line(timed);
    s += (a.timestamp ? timed : line) + "\n";
  };

  // 1. Scan (the scanner simulator stands in for a real scanner).
  console.begin("scan");
  auto t0 = std::chrono::steady_clock::now();
  const SynthParams sp = sample_radome(a);
  const SynthResult scan = synth_radome(sp);
  write_cloud(set.path("scan.ply"), scan.cloud);
  set.write("scan.truth.json", truth_to_json(scan.truth, sp));
  say_timed(fmt::format("{:<16}{:>9} points  ({} ogive {:.0f} x {:.0f} mm, {} stations, noise {} mm, "
                        "{} outliers, {} holes)",
                        "scan", scan.cloud.size(), "tangent", sp.shape.length_mm, sp.shape.diameter_mm, sp.views,
                        sp.noise_mm, scan.truth.outlier_points, sp.holes),
            seconds_since(t0));

  // 2. Calibration (paper 2.3.1, eq. 12): the sample cell puts the part in front of the robot as in
  // the paper's experiment (its published matrix, orthonormalised, maps the part frame to the robot
  // base, with the part moved to x = 2.2 m where the IRB 6700-200/2.60 reaches its apex). Ten
  // touched-up point pairs with 0.05 mm noise, as an integrator would measure them, go through the
  // same calibration as `cleanpath calibrate`.
  JobConfig run_job = job;
  // The sample cell's laser head is mounted 30 deg off the flange axis (as such heads usually are):
  // with a straight head the wrist passes through its singularity near the apex.
  if (run_job.tool.mount_tilt_deg == 0 && !run_job.tool.tcp_mm && !run_job.tool.tcp) run_job.tool.mount_tilt_deg = 30;
  // The sample cell stands the part on a single-axis turntable (an IRBP-type positioner, STN1) on
  // its axis, indexed between regions (all four dialects can drive or prompt it); --manual-turns
  // leaves it out (the operator turns the part).
  if (!a.manual_turns) run_job.robot.turntable = true;
  if (!run_job.robot.scan_to_robot) {
    Eigen::Isometry3d part_to_robot = parse_matrix4(
        {-0.999999, 0.00101104, 0.000331104, a.cell_x_mm, -0.00101122, -1, 0.000034034, -0.0950298, 0.000331193, 0.000033379,
         1, 25.4204, 0, 0, 0, 1},
        "the sample cell");
    const Eigen::Isometry3d scan_to_robot = part_to_robot * scan.truth.pose.inverse();
    std::vector<PointPair> pairs;
    std::string csv = "cloud_x,cloud_y,cloud_z,robot_x,robot_y,robot_z\n";
    const std::uint64_t state = sp.seed * 7919 + 17;
    for (int k = 0; k < 10; ++k) {
      const std::size_t i = (scan.truth.surface_points * static_cast<std::size_t>(2 * k + 1)) / 20;
      const Eigen::Vector3d c = scan.cloud.positions[i].cast<double>();
      Eigen::Vector3d noise;
      for (int d = 0; d < 3; ++d) noise[d] = 0.05 * (2 * unit_double(splitmix64(state + static_cast<std::uint64_t>(3 * k + d))) - 1);
      const Eigen::Vector3d rb = scan_to_robot * c + noise;
      pairs.push_back({c, rb, static_cast<std::uint64_t>(k + 2)});
      csv += fmt::format("{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f}\n", c.x(), c.y(), c.z(), rb.x(), rb.y(), rb.z());
    }
    const Calibration cal = calibrate(pairs, (dir / "calib_pairs.csv").string());
    // The same acceptance as `cleanpath calibrate` (0.05 mm noise gives an RMS near 0.05 mm).
    if (const CalibrationCheck check = check_calibration(pairs, cal); !check.ok)
      throw Error(dir / "calib_pairs.csv", "the sample cell's calibration is refused: " + check.problem);
    set.write("calib_pairs.csv", csv);
    set.write("calib.yaml", calibration_to_yaml(cal));
    run_job.robot.scan_to_robot = cal.scan_to_robot;
    run_job.robot.calibration_source = "calib.yaml";  // beside plan.json (a relative name: same bytes wherever DIR is)
    run_job.robot.calibration_rms_mm = cal.rms_mm;
    say(fmt::format("{:<16}10 point pairs, RMS {:.3f} mm (0.05 mm noise)", "calibrate", cal.rms_mm));
  }

  // 3. The job: preprocess (2.1.2), align (2.1.3), segment (2.2), plan (2.3), robot, verify.
  StageEvents events;
  events.begin = [&](const std::string& stage) { console.begin(stage); };
  bool heading = false;
  events.end = [&](const StageStats& st) {
    if (!std::exchange(heading, true)) say(stage_heading());
    say_timed(stage_text(st), st.seconds);
  };
  const JobResult r = run_pipeline(scan.cloud, run_job, "scan.ply", events);
  console.idle();

  // Checked against the simulator's truth.
  const Eigen::Vector3d true_axis = scan.truth.pose.linear() * Eigen::Vector3d::UnitZ();
  const double axis_err_deg =
      std::acos(std::clamp(r.frame.axis_scan.dot(true_axis), -1.0, 1.0)) * 180.0 / std::numbers::pi;
  say(fmt::format("{:<16}axis {} (fit RMS {:.3f} mm): error vs truth {:.3f} deg", "truth", r.frame.method,
                  r.frame.fit_rms_mm, axis_err_deg));
  const Eigen::Isometry3d part_to_shape = scan.truth.pose.inverse() * r.frame.scan_to_part.inverse();
  double worst_standoff = 0, worst_axis = 0;
  for (const Target& t : r.plan.path.targets) {
    if (t.kind != TargetKind::clean) continue;
    const Eigen::Vector3d q = part_to_shape * t.position;
    const Eigen::Vector3d c = scan.truth.shape.closest_point(q);
    const Eigen::Vector3d n = scan.truth.shape.normal_at(c);
    worst_standoff = std::max(worst_standoff, std::fabs((q - c).norm() - run_job.plan.focal_mm));
    worst_axis = std::max(worst_axis, std::acos(std::clamp(-(part_to_shape.linear() * t.tool_axis()).dot(n), -1.0, 1.0)) *
                                          180 / std::numbers::pi);
  }
  say(fmt::format("{:<16}cleaning targets vs the true surface: standoff error max {:.3f} mm, tool axis max {:.2f} deg "
                  "off the true normal",
                  "truth", worst_standoff, worst_axis));
  // The reported coverage against the footprint on the TRUE surface (the samples the scan measured).
  {
    const ShapeSamples ts = sample_shape(scan.truth.shape, 3.0);
    const Eigen::Isometry3d shape_to_part = part_to_shape.inverse();
    PointCloud tc;
    for (std::size_t i = 0; i < ts.positions.size(); ++i) {
      tc.positions.push_back((shape_to_part * ts.positions[i]).cast<float>());
      tc.normals.push_back((shape_to_part.linear() * ts.normals[i]).cast<float>());
    }
    const NeighbourIndex ti(tc);
    const std::vector<std::uint16_t> cnt = footprint_counts(tc, ti, r.plan.path, coverage_params(run_job));
    double meas = 0, cov = 0;
    for (std::size_t i = 0; i < ts.positions.size(); ++i) {
      const SurfaceModel::Projection pr = r.model->project(tc.positions[i].cast<double>());
      if (!r.model->measured(pr)) continue;
      meas += ts.area_mm2[i];
      if (cnt[i]) cov += ts.area_mm2[i];
    }
    say(fmt::format("{:<16}coverage on the true surface {:.2f} % (reported {:.2f} %) of the scanned area", "truth",
                    meas > 0 ? 100 * cov / meas : 0.0, 100 * r.coverage.coverage_fraction));
  }
  const PlanMetrics& m = r.plan.metrics;
  say(fmt::format("{:<16}{} layers, {} slices, {} targets; coverage {:.2f} % of the scanned area ({:.2f} % of the part), "
                  "overlap {:.2f} %, largest gap {:.1f} mm",
                  "plan", r.slices.layers.size(), r.slices.slices.size(), m.targets, 100 * r.coverage.coverage_fraction,
                  100 * r.coverage.part_coverage_fraction, 100 * r.coverage.overlap_fraction, r.coverage.max_gap_mm));
  if (r.touch_up.arcs > 0)
    say(fmt::format("{:<16}{} uncovered patches cleaned by {} short arcs ({:.2f} m laser-on{}): coverage {:.2f} -> {:.2f} %",
                    "touch-up", r.touch_up.spots, r.touch_up.arcs, r.touch_up.clean_length_mm / 1000,
                    r.touch_up_coverage.size() > 1 ? fmt::format(", {} rounds", r.touch_up_coverage.size()) : std::string(),
                    100 * r.coverage_before_touch_up, 100 * r.coverage.coverage_fraction));
  if (r.robot)
    say(fmt::format("{:<16}{}: {} region(s), {:.1f} % reachable, min |J5| {:.1f} deg, joint limit margin {:.1f} deg",
                    "robot", r.robot_setup.model, r.robot->ranges.size(), 100 * r.robot->reachable_fraction,
                    r.robot->min_j5_deg, r.robot->min_limit_margin_deg));
  if (r.robot) say(fmt::format("{:<16}{}", "cell", describe_cell(r)));
  say(fmt::format("{:<16}TCP {:.2f} mm/s, {:.3f} m2 covered in {:.1f} min (cell cycle, part turns included): "
                  "{:.2f} m2/h cell rate, {:.2f} m2/h laser-on (paper: 2.94 m2/h), utilisation {:.0f} %",
                  "process", r.plan.rates.tcp_speed_mm_s, m.covered_area_m2, m.cell_cycle_time_s / 60,
                  m.efficiency_m2_per_h, m.laser_on_rate_m2_per_h, 100 * m.utilisation));
  say(fmt::format("{:<16}{}", "safety", r.safety.summary()));

  // Every stage's output.
  console.begin("write");
  write_cloud(set.path("filtered.ply"), r.pre.cloud);
  set.write("align.json", frame_to_json(r.frame));
  write_cloud(set.path("aligned.ply"), r.part);
  write_slices_ply(set.path("slices.ply"), r.part, r.slices);
  write_slices_csv(set.path("slices.csv"), r.slices);
  write_unfolded_png(set.path("unfolded.png"), r.part, r.slices);
  const int code = stage_plan_outputs(r, run_job, set, a.timestamp, false);
  set.write("summary.txt", s);
  set.commit();
  console.idle();
  print_gate_verdict(r, false);
  std::string programs;
  for (const std::string& d : programs_written(r, run_job, false)) programs += " " + d + "/";
  out(fmt::format("\noutputs in {}/: scan.ply scan.truth.json calib_pairs.csv calib.yaml filtered.ply align.json "
                  "aligned.ply slices.ply slices.csv unfolded.png plan.json trajectory.csv report.html preview.png{}{}\n",
                  dir.string(), run_job.output.surface_ply ? " surface.ply" : "", programs));
  return code;
}

const Register reg{{"demo", "Run the whole job on the built-in sample radome and write every stage's output",
                    [](CLI::App& app) {
                      auto a = std::make_shared<DemoArgs>();
                      app.add_option("-o,--output", a->out_dir, "Output folder");
                      app.add_option("--points", a->points, "Points of the simulated scan")
                          ->check(CLI::Range(std::size_t{1000}, std::size_t{100000000}));
                      app.add_option("--seed", a->seed, "Seed of the simulated scan");
                      add_job_options(app, a->job);
                      app.add_option("--cell-x", a->cell_x_mm, "Sample cell: distance of the part axis from the robot base (mm)");
                      app.add_flag("--manual-turns", a->manual_turns,
                                   "Sample cell without its turntable: the operator turns the part between regions");
                      app.add_flag("!--no-timestamp", a->timestamp, "Leave creation times out (byte-identical reruns)");
                      return RunFn([a] { return run_demo(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
