#include "cleanpath/plan/process.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "cleanpath/core/error.hpp"
#include "plan/require.hpp"

namespace cleanpath {
using plan_detail::require;

CleaningMode parse_cleaning_mode(const std::string& name) {
  if (name == "continuous") return CleaningMode::continuous;
  if (name == "step") return CleaningMode::step;
  throw Error(fmt::format("plan.mode = '{}' is not a cleaning mode (continuous, step)", name));
}

std::string cleaning_mode_name(CleaningMode m) { return m == CleaningMode::continuous ? "continuous" : "step"; }

void validate(const ProcessParams& p) {
  const LaserParams& l = p.laser;
  require(std::isfinite(l.spot_mm) && l.spot_mm > 0, "laser.spot_mm", l.spot_mm, "must be > 0");
  require(std::isfinite(l.rep_rate_khz) && l.rep_rate_khz > 0, "laser.rep_rate_khz", l.rep_rate_khz, "must be > 0");
  require(std::isfinite(l.pulse_ns) && l.pulse_ns > 0, "laser.pulse_ns", l.pulse_ns, "must be > 0");
  require(std::isfinite(l.pulse_mj) && l.pulse_mj > 0, "laser.pulse_mj", l.pulse_mj, "must be > 0");
  require(std::isfinite(l.power_w) && l.power_w > 0, "laser.power_w", l.power_w, "must be > 0");
  require(l.spot_overlap >= 0 && l.spot_overlap < 1, "laser.spot_overlap", l.spot_overlap, "must be in [0, 1)");
  require(l.line_overlap >= 0 && l.line_overlap < 1, "laser.line_overlap", l.line_overlap, "must be in [0, 1)");
  require(std::isfinite(l.focal_depth_mm) && l.focal_depth_mm > 0, "laser.focal_depth_mm", l.focal_depth_mm,
          "must be > 0");
  require(std::isfinite(l.max_incidence_rad) && l.max_incidence_rad > 0 && l.max_incidence_rad < std::numbers::pi / 2,
          "laser.max_incidence_deg", l.max_incidence_rad * 180 / std::numbers::pi, "must be in (0, 90)");
  require(std::isfinite(p.line_mm) && p.line_mm > 0, "segment.h_mm", p.line_mm, "must be > 0");
  require(std::isfinite(p.field_w_mm) && p.field_w_mm > 0, "segment.w_mm", p.field_w_mm, "must be > 0");
}

ProcessRates process_rates(const ProcessParams& p) {
  validate(p);
  const LaserParams& l = p.laser;
  ProcessRates r;
  const double rep_hz = l.rep_rate_khz * 1e3;
  r.spot_pitch_mm = l.spot_mm * (1 - l.spot_overlap);
  r.line_pitch_mm = l.spot_mm * (1 - l.line_overlap);
  r.area_rate_mm2_s = rep_hz * r.spot_pitch_mm * r.line_pitch_mm;
  r.pulses_per_line = p.line_mm / r.spot_pitch_mm;
  r.line_rate_hz = rep_hz / r.pulses_per_line;
  if (p.mode == CleaningMode::continuous) {
    r.tcp_speed_mm_s = r.line_rate_hz * r.line_pitch_mm;
  } else {
    r.dwell_s = p.line_mm * p.field_w_mm / r.area_rate_mm2_s;
  }
  r.pulse_mj = l.pulse_mj;
  const double max_mj = l.power_w / rep_hz * 1e3;
  if (r.pulse_mj > max_mj * (1 + 1e-12)) {
    r.notes.push_back(fmt::format("laser: {} mJ x {} kHz = {:.0f} W exceeds the {} W source; the pulse energy "
                                  "is capped at {:.3g} mJ",
                                  l.pulse_mj, l.rep_rate_khz, l.pulse_mj * l.rep_rate_khz, l.power_w, max_mj));
    r.pulse_mj = max_mj;
  }
  const double spot_cm2 = std::numbers::pi / 4 * (l.spot_mm * 0.1) * (l.spot_mm * 0.1);
  r.fluence_j_cm2 = r.pulse_mj * 1e-3 / spot_cm2;
  r.peak_power_mw = r.pulse_mj * 1e-3 / (l.pulse_ns * 1e-9) * 1e-6;
  return r;
}

}  // namespace cleanpath
