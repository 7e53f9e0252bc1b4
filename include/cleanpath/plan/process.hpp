#pragma once
// The laser process model (paper Table 1 and section 3): how fast the TCP may move so that the
// surface is cleaned in one pass, and what that means for cycle time and area rate.
//
// A pulsed laser fires rep_rate pulses per second, spot diameter d. Neighbouring spots along the
// galvo line overlap by spot_overlap (spot pitch a = d (1 - spot_overlap)); neighbouring lines by
// line_overlap (line pitch b = d (1 - line_overlap)). The ideal area rate is rep_rate * a * b,
// independent of the line length (Table 1 values: 50 kHz, 0.34 mm, 0.5/0.5 -> 1445 mm²/s = 5.2 m²/h;
// the paper measured 2.94 m²/h for the whole job, i.e. including motion without the laser).
//  - continuous: the galvo sweeps a line of length h across the layer (along the meridian) while the
//    robot moves along the layer; line rate f = rep_rate * a / h, TCP speed v = f * b.
//  - step: the robot stops at each cleaning point and the galvo scans the h x w field; dwell = h w /
//    (rep_rate a b).
// The mean power rep_rate * pulse energy cannot exceed the source's power: when it would, the pulse
// energy is capped at power / rep_rate and a note says so (Table 1: 50 mJ max, 20-50 kHz, and the
// 1000 W source of section 3 deliver at most 20 mJ at 50 kHz). The defaults are Table 1 values that
// fit together: 50 kHz at 20 mJ is the 1000 W source's full power (50 mJ is the source's maximum
// single pulse, reached at 20 kHz), so a default job warns of nothing.
#include <string>
#include <vector>

namespace cleanpath {

enum class CleaningMode { continuous, step };
CleaningMode parse_cleaning_mode(const std::string& name);  ///< "continuous" | "step"
std::string cleaning_mode_name(CleaningMode m);

struct LaserParams {
  double spot_mm = 0.34;        ///< laser.spot_mm (Table 1: beam diameter 340 um)
  double rep_rate_khz = 50;     ///< laser.rep_rate_khz (Table 1: 20-50 kHz)
  double pulse_ns = 100;        ///< laser.pulse_ns (Table 1)
  double pulse_mj = 20;         ///< laser.pulse_mj (Table 1: at most 50; 20 mJ x 50 kHz = the 1000 W source)
  double power_w = 1000;        ///< laser.power_w (section 3: 1000 W source)
  double spot_overlap = 0.5;    ///< laser.spot_overlap, 0 <= . < 1
  double line_overlap = 0.5;    ///< laser.line_overlap, 0 <= . < 1
  double focal_depth_mm = 2;    ///< laser.focal_depth_mm: +- depth of focus
  double max_incidence_rad = 10 * 3.14159265358979323846 / 180;  ///< laser.max_incidence_deg
};

struct ProcessParams {
  CleaningMode mode = CleaningMode::continuous;
  LaserParams laser;
  double line_mm = 100;   ///< galvo line length (continuous) / field height (step): segment.h_mm
  double field_w_mm = 100;  ///< step mode field width: segment.w_mm
};

struct ProcessRates {
  double spot_pitch_mm = 0, line_pitch_mm = 0;
  double pulses_per_line = 0, line_rate_hz = 0;
  double tcp_speed_mm_s = 0;     ///< continuous mode cleaning speed (0 in step mode)
  double area_rate_mm2_s = 0;    ///< ideal: rep_rate * a * b
  double dwell_s = 0;            ///< step mode time per cleaning point (0 in continuous mode)
  double pulse_mj = 0;           ///< delivered pulse energy (capped by power)
  double fluence_j_cm2 = 0;      ///< pulse energy / spot area
  double peak_power_mw = 0;      ///< pulse energy / pulse width (MW)
  std::vector<std::string> notes;
};

/// Throws Error naming the laser.* key for values out of range.
void validate(const ProcessParams& p);
ProcessRates process_rates(const ProcessParams& p);

}  // namespace cleanpath
