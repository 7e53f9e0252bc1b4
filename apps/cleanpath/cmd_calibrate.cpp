// cleanpath calibrate PAIRS.csv [-o calib.yaml] [--units mm|m|in] [--max-rms MM] [--accept]: the
// scan-to-robot transform M (paper eq. 12) from point pairs picked in the scan and touched with the
// robot, printed with its residuals and optionally written as YAML for the job key
// robot.calibration. A calibration whose RMS is above --max-rms, or with a flagged pair (3x the
// median) farther off than that, is refused
// (exit 2, one line naming the likely cause, nothing written) unless --accept (written, with a
// warning): a 30 mm typo in one pair otherwise puts every focal point ~8 mm off the part.
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/log.hpp"
#include "cleanpath/robot/calibration.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct CalibrateArgs {
  std::string input, output;
  std::string units = "mm";
  double max_rms_mm = kDefaultMaxRmsMm;
  bool accept = false;
};

int run_calibrate(const CalibrateArgs& a) {
  if (!(a.max_rms_mm > 0) || !std::isfinite(a.max_rms_mm)) fail(fmt::format("calibrate: --max-rms must be > 0 mm, got {}", a.max_rms_mm));
  const Units units = parse_units(a.units);
  if (!a.output.empty()) check_output_is_not_input(a.output, {{a.input, "point pairs file"}});
  const double to_mm = units_to_mm(units);
  std::vector<PointPair> pairs = read_point_pairs(a.input);
  for (PointPair& p : pairs) p.cloud *= to_mm;  // the scan side into mm (the robot side is mm)
  Calibration c = calibrate(pairs, a.input);
  c.scan_units = units == Units::m ? "m" : units == Units::in ? "in" : "mm";
  const CalibrationCheck check = check_calibration(pairs, c, a.max_rms_mm);

  const Eigen::Matrix4d m = c.scan_to_robot.matrix();
  const double angle_deg = Eigen::AngleAxisd(c.scan_to_robot.linear()).angle() * 180.0 / std::numbers::pi;
  std::string s = fmt::format("{}: {} point pairs{} -> scan-to-robot transform M (p_robot = M p_scan, mm)\n", a.input,
                              pairs.size(), to_mm != 1 ? fmt::format(" (scan columns in {}, scaled to mm)", c.scan_units) : "");
  for (int i = 0; i < 4; ++i)
    s += fmt::format("  [{:12.8f} {:12.8f} {:12.8f} {:12.4f}]\n", m(i, 0), m(i, 1), m(i, 2), m(i, 3));
  s += fmt::format("rotation {:.4f} deg, translation {:.3f} mm\n", angle_deg, c.scan_to_robot.translation().norm());
  s += fmt::format("RMS residual {:.4f} mm (limit {} mm), median {:.4f} mm, max {:.4f} mm\n", c.rms_mm, a.max_rms_mm,
                   c.median_mm, c.max_mm);
  s += "pair  line  residual_mm\n";
  for (std::size_t i = 0; i < c.residuals_mm.size(); ++i) {
    const bool flagged = std::find(c.flagged.begin(), c.flagged.end(), static_cast<int>(i)) != c.flagged.end();
    s += fmt::format("{:4}  {:4}  {:10.4f}{}\n", i + 1, c.lines[i], c.residuals_mm[i],
                     flagged ? "  FLAGGED: above 3x the median, check this pair" : "");
  }
  if (!c.flagged.empty()) s += fmt::format("{} pair(s) flagged\n", c.flagged.size());
  // Refused: the table (stdout) shows the residuals, the one error line says why; nothing written.
  if (!check.ok && !a.accept) {
    out(s);
    throw Error(a.input, check.problem + " (--accept writes it anyway)");
  }
  if (!a.output.empty()) write_file_atomic(a.output, calibration_to_yaml(c));
  if (!check.ok) log::warn("{}: {}; written anyway (--accept)", a.input, check.problem);
  if (!a.output.empty()) s += fmt::format("wrote {}\n", a.output);
  out(s);
  return kExitOk;
}

const Register reg{{"calibrate", "Scan-to-robot calibration (paper eq. 12) from point pairs: prints M and residuals, writes calib.yaml",
                    [](CLI::App& app) {
                      auto a = std::make_shared<CalibrateArgs>();
                      app.add_option("PAIRS", a->input,
                                     "CSV of cloud_x,cloud_y,cloud_z,robot_x,robot_y,robot_z rows (scan columns in --units, robot mm; a header line allowed; "
                                     "at least 3 non-collinear pairs)")
                          ->required();
                      app.add_option("-o,--output", a->output, "Write the calibration YAML (for the job key robot.calibration)");
                      app.add_option("--units", a->units,
                                     "Unit of the scan (cloud) columns: mm|m|in, scaled to mm before the fit (the robot "
                                     "columns are mm); plan that scan with the same --units")
                          ->capture_default_str();
                      app.add_option("--max-rms", a->max_rms_mm,
                                     "Refuse (exit 2, nothing written) a calibration whose RMS residual, or a flagged "
                                     "pair's residual, is above this (mm)")
                          ->capture_default_str();
                      app.add_flag("--accept", a->accept,
                                   "Write the calibration even when it is refused (RMS above --max-rms, or a flagged "
                                   "pair off by more than it), with a warning");
                      return RunFn([a] { return run_calibrate(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
