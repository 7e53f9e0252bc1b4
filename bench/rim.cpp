// bench/rim: where the part ends (issue 26), on the simulator's TRUE surface. The five shapes at
// L/D 0.5-2.5, full random-pose scans (0.3 mm noise), clean, with 1 % and 5 % outliers (70 % in
// the box, 30 % flying pixels at the silhouettes), without and with a 60 mm fixture ring and table
// under the rim. Per case: rings, the true coverage of the lowest and the highest 5 % height band
// and the worst 5 % band, the plan's reported coverage, the lowest laser-on focal point against
// the true base, rings below the apex cap whose in-focus band is under half the line, the laser-on
// rate and its ratio to the same shape's clean scan, the gate. Prints a Markdown table; a
// measurement, reported in BENCHMARK.md ("The rim").
//
//   build/release/bench/rim [--points N] [--set key=value ...]
#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "../tests/support/true_surface.hpp"
#include "bench_support.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/job/config.hpp"
#include "cleanpath/job/pipeline.hpp"

int main(int argc, char** argv) {
  using namespace cleanpath;
  std::size_t points = 150000;
  JobConfig job;
  try {
    for (int i = 1; i < argc; ++i) {
      if (!std::strcmp(argv[i], "--points") && i + 1 < argc) points = std::strtoul(argv[++i], nullptr, 10);
      else if (!std::strcmp(argv[i], "--set") && i + 1 < argc) apply_override(job, argv[++i]);
      else {
        fmt::print(stderr, "usage: rim [--points N] [--set key=value ...]\n");
        return 2;
      }
    }
    const std::vector<bench::Shape> cases = bench::true_coverage_shapes();
    const CoverageParams cp = coverage_params(job);
    fmt::print("| radome | outliers | fixture | rings | lowest 5 % true | highest 5 % true | worst band true | reported % | "
               "lowest focus mm | slivers (base) | laser-on m2/h | vs clean | gate |\n");
    fmt::print("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    double worst_band = 1, worst_focus = 1e9, worst_ratio = 1e9;
    int slivers_total = 0, base_total = 0;
    for (const bench::Shape& c : cases) {
      double clean_rate = 0;
      for (const double fixture : {0.0, 60.0})
        for (const double outliers : {0.0, 0.01, 0.05}) {
          SynthParams sp = bench::scan_of(c, points, 0.3, 5);
          sp.outliers = outliers;
          sp.fixture_mm = fixture;
          const SynthResult scan = synth_radome(sp);
          JobResult r;
          try {
            r = run_pipeline(scan.cloud, job, c.name);
          } catch (const Error& e) {
            fmt::print("| {} | {:.0f} % | {} | error: {} |\n", c.name, 100 * outliers, fixture > 0 ? "yes" : "no", e.what());
            continue;
          }
          const Eigen::Isometry3d shape_to_part = r.frame.scan_to_part * scan.truth.pose;
          const Eigen::Isometry3d part_to_shape = shape_to_part.inverse();
          const test::TrueSamples ts = test::true_samples(sp.shape, shape_to_part, 2.5);
          const test::TrueCoverage tc = test::true_coverage(ts, r, cp, c.length);
          // 20 bands of 5 % of the true height.
          std::vector<double> a(20, 0), cov(20, 0);
          for (std::size_t i = 0; i < ts.area.size(); ++i) {
            const auto b = static_cast<std::size_t>(std::clamp(static_cast<int>(ts.z[i] / c.length * 20), 0, 19));
            a[b] += ts.area[i];
            cov[b] += tc.count[i] ? ts.area[i] : 0.0;
          }
          double band_min = 1;
          for (std::size_t b = 0; b < 20; ++b)
            if (a[b] > 0) band_min = std::min(band_min, cov[b] / a[b]);
          double lowest = 1e9;
          for (const Target& t : r.plan.path.targets)
            if (t.kind == TargetKind::clean && t.laser) lowest = std::min(lowest, (part_to_shape * t.focus).z());
          // Slivers: rings below the apex cap whose in-focus band is under half the line, those in the
          // bottom 20 % of the height (the rim's) apart from the rest (near a pointed apex the band
          // shrinks with the curvature).
          int slivers = 0, base_slivers = 0;
          const auto& L = r.slices.layers;
          for (std::size_t l = 0; l + 1 < L.size(); ++l)
            if (L[l].band_mm < 0.5 * job.segment.h_mm) ++slivers, base_slivers += L[l].ring_z < 0.2 * c.length;
          const double rate = r.plan.metrics.laser_on_rate_m2_per_h;
          if (fixture == 0 && outliers == 0) clean_rate = rate;
          const double ratio = clean_rate > 0 ? rate / clean_rate : 0;
          fmt::print("| {} | {:.0f} % | {} | {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:+.2f} | {} ({}) | {:.2f} | {:.3f} | {} |\n",
                     c.name, 100 * outliers, fixture > 0 ? "yes" : "no", L.size(), 100 * cov[0] / a[0],
                     100 * cov[19] / a[19], 100 * band_min, 100 * r.coverage.coverage_fraction, lowest, slivers, base_slivers,
                     rate, ratio,
                     r.safety.ok() ? "pass" : "REFUSED");
          std::fflush(stdout);
          worst_band = std::min(worst_band, band_min), worst_focus = std::min(worst_focus, lowest);
          worst_ratio = std::min(worst_ratio, ratio), slivers_total += slivers, base_total += base_slivers;
        }
    }
    fmt::print("\nworst: 5 % band {:.2f} %, lowest laser-on focus {:+.2f} mm from the true base, laser-on rate {:.3f} of the "
               "clean scan's, {} sliver rings in all, {} of them in the bottom 20 %\n",
               100 * worst_band, worst_focus, worst_ratio, slivers_total, base_total);
  } catch (const Error& e) {
    fmt::print(stderr, "rim: {}\n", e.what());
    return 2;
  }
  return 0;
}
