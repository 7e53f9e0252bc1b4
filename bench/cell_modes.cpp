// bench/cell_modes: the cell cycle of one radome three ways (issue 18): the operator turning the
// part between regions (robot.turn_time_s each, the arm at home meanwhile), an indexed turntable
// (the table turns between regions, laser off) and a coordinated one (the table turns during each
// ring, one pass). Five shapes in the sample cell of the demo (the part axis 2.2 m in front of an
// IRB 6700-200/2.60, the head tilted 30 deg), 150 k points, 0.3 mm noise, full scans. Prints a
// Markdown table. Not a Google Benchmark: a measurement, reported in BENCHMARK.md.
//
//   build/release/bench/cell_modes [--points N] [--cell-x MM] [--set key=value ...]
#include <fmt/format.h>

#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/job/config.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/robot/calibration.hpp"

int main(int argc, char** argv) {
  using namespace cleanpath;
  std::size_t points = 150000;
  double cell_x = 2200;
  JobConfig base;
  base.tool.mount_tilt_deg = 30;
  try {
    for (int i = 1; i < argc; ++i) {
      if (!std::strcmp(argv[i], "--points") && i + 1 < argc) points = std::strtoul(argv[++i], nullptr, 10);
      else if (!std::strcmp(argv[i], "--cell-x") && i + 1 < argc) cell_x = std::strtod(argv[++i], nullptr);
      else if (!std::strcmp(argv[i], "--set") && i + 1 < argc) apply_override(base, argv[++i]);
      else {
        fmt::print(stderr, "usage: cell_modes [--points N] [--cell-x MM] [--set key=value ...]\n");
        return 2;
      }
    }
    const std::vector<bench::Shape> cases = {
        {"ogive 1200x900 (demo)", RadomeShapeKind::tangent_ogive, 1200, 900},
        {"dome 500x900", RadomeShapeKind::ellipsoid, 500, 900},
        {"paraboloid 1100x800", RadomeShapeKind::paraboloid, 1100, 800},
        {"cone 900x700", RadomeShapeKind::blunted_cone, 900, 700},
        {"von Karman 1600x900", RadomeShapeKind::von_karman, 1600, 900},
    };
    const Eigen::Isometry3d part_to_robot =
        parse_matrix4({-1, 0, 0, cell_x, 0, -1, 0, 0, 0, 0, 1, 25, 0, 0, 0, 1}, "the sample cell");
    fmt::print("| radome | cell | regions | reachable % | home moves | robot cycle s | between regions s | home moves s | "
               "cell cycle min | cell m2/h | gate |\n");
    fmt::print("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const bench::Shape& c : cases) {
      const SynthParams sp = bench::scan_of(c, points, 0.3, 7);
      const SynthResult scan = synth_radome(sp);
      for (const char* mode : {"manual", "indexed", "coordinated"}) {
        JobConfig job = base;
        job.robot.scan_to_robot = part_to_robot * scan.truth.pose.inverse();
        job.robot.turntable = std::string(mode) != "manual";
        job.turntable.coordinated = std::string(mode) == "coordinated";
        std::string row;
        try {
          const JobResult r = run_pipeline(scan.cloud, job, c.name);
          const PlanMetrics& m = r.plan.metrics;
          row = fmt::format("| {} | {} | {} | {:.1f} | {} | {:.0f} | {:.0f} | {:.0f} | {:.1f} | {:.2f} | {} |", c.name, mode,
                            r.robot->ranges.size(), 100 * r.robot->reachable_fraction, r.cell.home_moves, m.cycle_time_s,
                            m.region_change_s, m.home_move_s, m.cell_cycle_time_s / 60, m.efficiency_m2_per_h,
                            r.safety.ok() ? "pass" : "REFUSED: " + r.safety.summary().substr(0, 60));
        } catch (const Error& e) {
          row = fmt::format("| {} | {} | - | - | - | - | - | - | - | - | error: {} |", c.name, mode, e.what());
        }
        fmt::print("{}\n", row);
        std::fflush(stdout);
      }
    }
  } catch (const Error& e) {
    fmt::print(stderr, "cell_modes: {}\n", e.what());
    return 2;
  }
  return 0;
}
