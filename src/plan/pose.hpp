#pragma once
// Internal to plan/: the pieces of a tool pose the planner (plan.cpp) and the touch-up pass
// (touch_up.cpp) build their targets from, so that both orient and lift the head the same way.
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cleanpath/plan/path.hpp"
#include "cleanpath/plan/surface_model.hpp"

namespace cleanpath::plan_detail {

/// Angle a mapped into [base, base + 2 pi).
inline double wrap_from(double a, double base) {
  constexpr double kTwoPi = 2 * std::numbers::pi;
  double d = std::fmod(a - base, kTwoPi);
  if (d < 0) d += kTwoPi;
  return base + d;
}

/// The tool frame (plan/plan.hpp): z = -n, x = travel perpendicular to z, sign kept from prev_x.
inline Eigen::Matrix3d tool_frame(const Eigen::Vector3d& n, const Eigen::Vector3d& travel, const Eigen::Vector3d* prev_x) {
  const Eigen::Vector3d z = -n.normalized();
  Eigen::Vector3d x = travel - travel.dot(z) * z;
  if (x.norm() < 1e-9 * std::max(1.0, travel.norm())) {
    x = prev_x ? Eigen::Vector3d(*prev_x - prev_x->dot(z) * z) : z.unitOrthogonal();
    if (x.norm() < 1e-9) x = z.unitOrthogonal();
  }
  x.normalize();
  if (prev_x && x.dot(*prev_x) < 0) x = -x;
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return r;
}

/// `t` moved back along its tool axis by d (the head away from the part): a laser-off move of
/// `kind` at `speed`, no dwell, no slice; layer, region, fine and touch_up as t's.
inline Target lifted(const Target& t, double d, TargetKind kind, double speed) {
  Target l = t;
  l.position = t.position - d * t.tool_axis();
  l.focus = t.focus - d * t.tool_axis();
  l.kind = kind;
  l.laser = false;
  l.dwell_s = 0;
  l.slice = -1;
  l.speed_mm_s = speed;
  return l;
}

/// plan.unscanned = skip: the laser off at every laser-on clean target (only the touch-up pass's
/// with `touch_up_only`) whose focal point is over surface the scan did not measure. Returns how
/// many it switched off.
inline std::size_t laser_off_over_unscanned(Path& path, const SurfaceModel& model, bool touch_up_only = false) {
  std::size_t n = 0;
  for (Target& t : path.targets) {
    if ((touch_up_only && !t.touch_up) || t.kind != TargetKind::clean || !(t.laser || t.dwell_s > 0)) continue;
    if (model.measured(model.project(t.focus))) continue;
    t.laser = false;
    t.dwell_s = 0;
    ++n;
  }
  return n;
}

}  // namespace cleanpath::plan_detail
