// cleanpath demo [-o DIR]: the whole job on the built-in sample radome. It synthesises a scan with
// known ground truth (a tangent-ogive radome seen from four scanner stations, with noise, outliers,
// two holes and a random pose), runs every stage that exists, writes each stage's output, and
// checks the result against the truth it knows.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <numbers>

#include "cleanpath/align/align.hpp"
#include "cleanpath/cloud/io.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/preprocess/preprocess.hpp"
#include "cleanpath/segment/segment.hpp"
#include "cleanpath/segment/slices_io.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {
namespace fs = std::filesystem;

struct DemoArgs {
  std::string out_dir = "out/demo";
  std::size_t points = 600000;
  std::uint64_t seed = 1;
  JobCli job;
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
  std::string s;
  auto say = [&](const std::string& line) {
    out(line + "\n");
    s += line + "\n";
  };

  // 1. Scan (the scanner simulator stands in for a real scanner).
  auto t0 = std::chrono::steady_clock::now();
  const SynthParams sp = sample_radome(a);
  const SynthResult scan = synth_radome(sp);
  write_cloud(dir / "scan.ply", scan.cloud);
  write_file_atomic(dir / "scan.truth.json", truth_to_json(scan.truth, sp));
  say(fmt::format("{:<16}{:>9} points  ({} ogive {:.0f} x {:.0f} mm, {} stations, noise {} mm, "
                  "{} outliers, {} holes)  {:.2f} s",
                  "scan", scan.cloud.size(), "tangent", sp.shape.length_mm, sp.shape.diameter_mm, sp.views,
                  sp.noise_mm, scan.truth.outlier_points, sp.holes, seconds_since(t0)));

  // 2. Preprocess (paper 2.1.2).
  const PreprocessResult pre = preprocess(scan.cloud, job.preprocess);
  for (const auto& st : pre.stages)
    say(fmt::format("{:<16}{:>9} -> {:>9} points  {:.2f} s", st.name, st.points_in, st.points_out,
                    st.seconds));
  write_cloud(dir / "filtered.ply", pre.cloud);

  // 3. Align (paper 2.1.3), checked against the simulator's truth.
  t0 = std::chrono::steady_clock::now();
  const Frame frame = align(pre.cloud, job.align);
  const Eigen::Vector3d true_axis = scan.truth.pose.linear() * Eigen::Vector3d::UnitZ();
  const double axis_err_deg =
      std::acos(std::clamp(frame.axis_scan.dot(true_axis), -1.0, 1.0)) * 180.0 / std::numbers::pi;
  const Eigen::Vector3d true_origin = scan.truth.pose.translation();
  const Eigen::Vector3d d = frame.origin_scan - true_origin;
  const double origin_off_axis = (d - d.dot(true_axis) * true_axis).norm();
  say(fmt::format("{:<16}axis {} (fit RMS {:.3f} mm)  error vs truth {:.3f} deg, origin {:.2f} mm "
                  "off axis, {:.2f} mm along  {:.2f} s",
                  "align", frame.method, frame.fit_rms_mm, axis_err_deg, origin_off_axis, d.dot(true_axis),
                  seconds_since(t0)));
  write_file_atomic(dir / "align.json", frame_to_json(frame));
  const PointCloud part = to_part_frame(pre.cloud, frame);
  write_cloud(dir / "aligned.ply", part);

  // 4. Segment (paper 2.2): layers x sectors = slices.
  t0 = std::chrono::steady_clock::now();
  const Slices slices = segment(part, job.segment);
  say(fmt::format("{:<16}{} layers, {} slices ({} layering, h {} mm, w {} mm), {} merges  {:.2f} s",
                  "segment", slices.layers.size(), slices.slices.size(), layering_name(job.segment.layering),
                  job.segment.h_mm, job.segment.w_mm, slices.merged_notes.size(), seconds_since(t0)));
  write_slices_ply(dir / "slices.ply", part, slices);
  write_slices_csv(dir / "slices.csv", slices);
  write_unfolded_png(dir / "unfolded.png", part, slices);

  out(fmt::format("\noutputs in {}/: scan.ply scan.truth.json filtered.ply align.json aligned.ply "
                  "slices.ply slices.csv unfolded.png\n",
                  dir.string()));
  write_file_atomic(dir / "summary.txt", s);
  return kExitOk;
}

const Register reg{{"demo", "Run the whole job on the built-in sample radome and write every stage's output",
                    [](CLI::App& app) {
                      auto a = std::make_shared<DemoArgs>();
                      app.add_option("-o,--out", a->out_dir, "Output directory");
                      app.add_option("--points", a->points, "Points of the simulated scan")
                          ->check(CLI::Range(std::size_t{1000}, std::size_t{100000000}));
                      app.add_option("--seed", a->seed, "Seed of the simulated scan");
                      add_job_options(app, a->job);
                      return RunFn([a] { return run_demo(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
