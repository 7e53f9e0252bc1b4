// bench/true_coverage: the plan's coverage measured on the simulator's TRUE surface (issue 16), for
// the five shapes at L/D 0.5-2.5, 0.3 and 0.5 mm noise, full scans. Prints a Markdown table:
// layers, true coverage (measured part), the apex band (top 5 % of height), overlap, the share lost
// out of focus / beyond the incidence limit, the plan's own reported coverage, laser-on rate and
// cell efficiency (m²/h), cycle time. Not a Google Benchmark: a measurement, reported in BENCHMARK.md.
//
//   build/release/bench/true_coverage [--points N] [--quick] [--set key=value ...]
//
// --quick: the 0.5 mm noise half only. --set: job overrides, as `cleanpath plan --set`.
#include <fmt/format.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/job/config.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "../tests/support/true_surface.hpp"

int main(int argc, char** argv) {
  using namespace cleanpath;
  std::size_t points = 150000;
  bool quick = false;
  JobConfig job;
  try {
    for (int i = 1; i < argc; ++i) {
      if (!std::strcmp(argv[i], "--points") && i + 1 < argc) points = std::strtoul(argv[++i], nullptr, 10);
      else if (!std::strcmp(argv[i], "--quick")) quick = true;
      else if (!std::strcmp(argv[i], "--set") && i + 1 < argc) apply_override(job, argv[++i]);
      else {
        fmt::print(stderr, "usage: true_coverage [--points N] [--quick] [--set key=value ...]\n");
        return 2;
      }
    }
    const std::vector<bench::Shape> cases = bench::true_coverage_shapes();
    fmt::print("| radome | noise mm | layers | true coverage % | apex % | overlap % | out of focus % | reported % | "
               "laser-on m2/h | cell m2/h | cycle s | gate | plan s |\n");
    fmt::print("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    double worst = 1, worst_apex = 1, worst_rate = 1e9, worst_overlap = 0;
    for (const double noise : quick ? std::vector<double>{0.5} : std::vector<double>{0.3, 0.5}) {
      for (const bench::Shape& c : cases) {
        const SynthParams sp = bench::scan_of(c, points, noise, 7);
        const SynthResult scan = synth_radome(sp);
        const auto t0 = std::chrono::steady_clock::now();
        const JobResult r = run_pipeline(scan.cloud, job, c.name);
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const Eigen::Isometry3d shape_to_part = r.frame.scan_to_part * scan.truth.pose;
        const test::TrueSamples ts = test::true_samples(sp.shape, shape_to_part, 2.5);
        const test::TrueCoverage tc = test::true_coverage(ts, r, coverage_params(job), c.length);
        const PlanMetrics& m = r.plan.metrics;
        fmt::print("| {} | {} | {} | {:.2f} | {:.1f} | {:.1f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.0f} | {} | {:.1f} |\n", c.name,
                   noise, r.slices.layers.size(), 100 * tc.coverage, 100 * tc.apex, 100 * tc.overlap, 100 * tc.out_of_focus,
                   100 * r.coverage.coverage_fraction, m.laser_on_rate_m2_per_h, m.efficiency_m2_per_h, m.cell_cycle_time_s,
                   r.safety.ok() ? "pass" : "REFUSED", secs);
        std::fflush(stdout);
        worst = std::min(worst, tc.coverage), worst_apex = std::min(worst_apex, tc.apex);
        worst_rate = std::min(worst_rate, m.laser_on_rate_m2_per_h), worst_overlap = std::max(worst_overlap, tc.overlap);
      }
    }
    fmt::print("\nworst: coverage {:.2f} %, apex {:.1f} %, overlap {:.1f} %, laser-on {:.2f} m2/h\n", 100 * worst,
               100 * worst_apex, 100 * worst_overlap, worst_rate);
  } catch (const Error& e) {
    fmt::print(stderr, "true_coverage: {}\n", e.what());
    return 2;
  }
  return 0;
}
