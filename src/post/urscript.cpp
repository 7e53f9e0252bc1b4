// Universal Robots URScript writer (post/urscript.hpp). Poses p[x, y, z, rx, ry, rz] in m and an
// axis-angle vector in rad; movel(pose, a, v, t, r) with a in m/s^2, v in m/s, r the blend radius.
#include "cleanpath/post/urscript.hpp"

#include <fmt/format.h>

#include <cmath>

#include "cleanpath/core/error.hpp"
#include "post/common.hpp"

namespace cleanpath {
namespace {
using post_detail::fixed;
constexpr int kM = 7;     // m: 0.1 um
constexpr int kRad = 10;  // rad

std::string pose_text(const Eigen::Vector3d& p_mm, const Eigen::Quaterniond& q) {
  const Eigen::Vector3d rv = rotation_vector(q);
  return fmt::format("p[{},{},{},{},{},{}]", fixed(p_mm.x() / 1000, kM), fixed(p_mm.y() / 1000, kM),
                     fixed(p_mm.z() / 1000, kM), fixed(rv.x(), kRad), fixed(rv.y(), kRad), fixed(rv.z(), kRad));
}
}  // namespace

Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond u = post_detail::canonical(q);  // w >= 0: angle in [0, pi]
  const Eigen::Vector3d v = u.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v / u.w();  // angle ~ 2 s / w; no division by a vanishing sine
  return v * (2.0 * std::atan2(s, u.w()) / s);
}

PostFile write_urscript(const Program& p) {
  post_detail::validate(p, "urscript", 64);
  if (p.turntable.coordinated)
    fail("post urscript: URScript has no external axis for a coordinated turntable; not written (turntable.mode indexed "
         "writes it with manual prompts)");
  std::string s;
  const auto line = [&](int indent, const std::string& text) {
    s.append(static_cast<std::size_t>(indent) * 2, ' ');
    s += text;
    s += '\n';
  };
  const int dout = p.ur_laser_output;
  // No external axis: a turntable is turned by the operator to each routine's angle, the targets
  // expressed in the fixed work object (the part at that angle).
  const auto in_wobj = [&](const ProgramTarget& t) -> std::pair<Eigen::Vector3d, Eigen::Quaterniond> {
    if (!p.turntable.present) return {t.position, t.orientation};
    const Eigen::Isometry3d turn = p.base_to_wobj.inverse() * post_detail::wobj_on_table(p, t.table_deg);
    return {turn * t.position, Eigen::Quaterniond(turn.rotation()) * t.orientation};
  };
  line(0, fmt::format("def {}():", p.name));
  for (const std::string& h : post_detail::header_lines(p)) line(1, "# " + h);
  if (!p.robot_model.empty()) line(1, "# robot: " + p.robot_model);
  line(1, "# Poses are the TCP (laser focal point) in the work object frame wobj; m, rad, m/s.");
  line(1, fmt::format("# Laser off on every stop: in Installation > I/O Setup set digital output {} to 'Low' on program "
                      "stop (Action in program state change).", dout));
  line(1, "# Start from a safe position: the first move of each routine is a joint move (movej) to its approach point.");
  if (p.turntable.present)
    line(1, fmt::format("# URScript drives no external axis: turn the turntable {} by hand to the angle each prompt asks for.",
                        p.turntable.unit));
  line(1, fmt::format("set_tcp({})", pose_text(p.tool.tcp_mm, p.tool.tcp_orientation)));
  line(1, fmt::format("set_payload({}, [{}, {}, {}])", fixed(p.tool.mass_kg, 3), fixed(p.tool.cog_mm.x() / 1000, 6),
                      fixed(p.tool.cog_mm.y() / 1000, 6), fixed(p.tool.cog_mm.z() / 1000, 6)));
  line(1, fmt::format("wobj = {}", pose_text(p.base_to_wobj.translation(), Eigen::Quaterniond(p.base_to_wobj.rotation()))));
  const std::string blend = fixed(p.zone_mm / 1000, 6);
  for (const Routine& r : p.routines) {
    line(1, fmt::format("def {}():", r.name));
    const std::size_t n = r.targets.size();
    // Laser state wanted on each move and left after each target; a switch needs a stop point.
    std::vector<bool> want(n), after(n);
    for (std::size_t i = 0; i < n; ++i) {
      want[i] = i == 0 ? false : r.targets[i].laser;
      after[i] = i + 1 == n ? false : (r.targets[i].dwell_s > 0 || want[i]);
    }
    bool laser = false;
    for (std::size_t i = 0; i < n; ++i) {
      const ProgramTarget& t = r.targets[i];
      const bool stop = t.fine || t.dwell_s > 0 || i + 1 == n || p.zone_mm <= 0 || want[i + 1] != after[i];
      if (want[i] != laser) line(2, fmt::format("set_standard_digital_out({}, {})", dout, want[i] ? "True" : "False"));
      laser = want[i];
      const double v = (i == 0 ? p.travel_speed_mm_s : t.speed_mm_s) / 1000;
      const auto [pos, ori] = in_wobj(t);
      if (i == 0)
        line(2, fmt::format("movej(pose_trans(wobj, {}), a=1.0, v=0.5, r={})", pose_text(pos, ori), stop ? "0" : blend));
      else
        line(2, fmt::format("movel(pose_trans(wobj, {}), a=1.2, v={}, r={})", pose_text(pos, ori), fixed(v, 5),
                            stop ? "0" : blend));
      if (t.dwell_s > 0) {
        if (!laser) line(2, fmt::format("set_standard_digital_out({}, True)", dout));
        laser = true;
        line(2, fmt::format("sleep({})", fixed(t.dwell_s, 3)));
      }
      if (i + 1 == n && laser) line(2, fmt::format("set_standard_digital_out({}, False)", dout));
      if (i + 1 == n) laser = false;
    }
    line(1, "end");
  }
  line(1, fmt::format("set_standard_digital_out({}, False)", dout));
  if (p.ur_laser_ready_input >= 0) {
    line(1, fmt::format("while not get_standard_digital_in({}):", p.ur_laser_ready_input));
    line(2, "sleep(0.1)");
    line(1, "end");
  }
  const bool prompts = p.routines.size() > 1;
  for (const Routine& r : p.routines) {
    if (prompts) {
      // Absolute, so a restart asks for the right angle (the mark: the part's azimuth zero).
      const std::string what = p.turntable.present ? "Turn the turntable" : "Turn the part";
      line(1, fmt::format("popup(\"{} to {} deg (mark at 0 deg), then press Continue\", \"cleanpath\", "
                          "False, False, blocking=True)", what, fixed(r.turn_deg, 2)));
    }
    line(1, fmt::format("{}()", r.name));
  }
  line(0, "end");
  return {p.name + ".script", std::move(s)};
}

}  // namespace cleanpath
