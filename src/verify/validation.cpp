#include "cleanpath/verify/validation.hpp"

#include "cleanpath/plan/head_clearance.hpp"

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <map>
#include <numbers>

namespace cleanpath {
namespace {

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

/// Smallest distance from p to the segment [a, b].
double segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

}  // namespace

std::string SafetyReport::summary() const {
  std::string plan;
  for (const std::string& f : plan_failures) plan += fmt::format("{}{}", plan.empty() ? "" : "; ", f);
  if (violations.empty()) return plan.empty() ? fmt::format("all {} targets pass", targets) : fmt::format("all {} targets pass; {}", targets, plan);
  std::map<std::string, std::size_t> n;
  for (const Violation& v : violations) ++n[v.check];
  std::string s;
  for (const auto& [k, c] : n) s += fmt::format("{}{} {}", s.empty() ? "" : ", ", c, k);
  return fmt::format("{} violations on {} targets: {}{}{}", violations.size(), targets, s, plan.empty() ? "" : "; ", plan);
}

SafetyReport check_plan(const PointCloud& cloud, const NeighbourIndex& index, const Path& path,
                        const std::vector<double>& standoff, const std::vector<double>& incidence,
                        const std::vector<TargetRobotCheck>& robot, const Eigen::Isometry3d& part_to_robot,
                        const SafetyParams& p, const SurfaceModel* model,
                        const std::vector<std::uint8_t>* measured) {
  const auto& ts = path.targets;
  std::vector<std::vector<Violation>> per(ts.size());
  const double max_inc_deg = p.max_incidence_rad * 180 / std::numbers::pi;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ts.size(), 64), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const Target& t = ts[i];
      auto& v = per[i];
      const double qn = t.orientation.norm();
      if (!finite(t.position) || !finite(t.focus) || !t.orientation.coeffs().allFinite() ||
          std::fabs(qn - 1) > 1e-9 || !std::isfinite(t.speed_mm_s) || t.speed_mm_s <= 0) {
        v.push_back({i, "finite", "non-finite or invalid pose or speed"});
        continue;  // nothing else can be measured
      }
      if (i < robot.size()) {
        if (!robot[i].reachable) v.push_back({i, "reach", "no inverse kinematics solution"});
        else if (!robot[i].within_limits) v.push_back({i, "limits", "outside the joint limits"});
      }
      // ---- joint_step (issue 14): no joint jump under the laser ----
      // A step that is not a number cannot be shown to be within the limit: refused too.
      if (i < robot.size() && (robot[i].laser_on || t.laser) && !(robot[i].step_deg <= p.max_joint_step_deg))
        v.push_back({i, "joint_step", fmt::format("J{} steps {:.1f} deg on a laser-on move (limit {} deg)",
                                                  robot[i].step_joint + 1, robot[i].step_deg, p.max_joint_step_deg)});
      // ---- end joint_step ----
      const bool firing = t.kind == TargetKind::clean && (t.laser || t.dwell_s > 0);
      if (t.kind == TargetKind::clean) {
        // Every clean target is judged (module comment): no number is a violation, not a pass.
        const double s = i < standoff.size() ? standoff[i] : NAN;
        if (!std::isfinite(s))
          v.push_back({i, "standoff", "no surface measured under the focal point: cannot be judged"});
        else if (std::fabs(s) > p.standoff_tol_mm)
          v.push_back({i, "standoff", fmt::format("focal point {:+.2f} mm from the part surface (tolerance {} mm)", s,
                                                  p.standoff_tol_mm)});
        const double a = i < incidence.size() ? incidence[i] : NAN;
        if (!std::isfinite(a))
          v.push_back({i, "incidence", "no surface normal under the focal point: cannot be judged"});
        else if (a > max_inc_deg)
          v.push_back({i, "incidence", fmt::format("tool axis {:.2f} deg from the surface normal (limit {} deg)", a,
                                                   max_inc_deg)});
        if (firing && model && measured && i < measured->size() && !(*measured)[i] && !p.allow_unmeasured)
          v.push_back({i, "unscanned", "laser on over surface the scan did not measure (plan.unscanned)"});
      }
      if (model && firing) {
        // The beam from the head to 5 mm before the focal point must stay outside the part.
        const Eigen::Vector3d d = t.focus - t.position;
        const double len = d.norm();
        for (double s = 0; s < len - 5; s += 5) {
          if (model->inside(t.position + d * (s / len))) {
            v.push_back({i, "beam", fmt::format("the beam enters the part {:.0f} mm before the focal point", len - s)});
            break;
          }
        }
      }
      // Clearance: the tool point and the head's body (module comment).
      const Eigen::Vector3d a0 = t.position;
      const Eigen::Vector3d a1 = t.position - p.head_length_mm * t.tool_axis();
      const double reach = p.head_radius_mm + p.clearance_mm;
      const double step = std::max(1.0, p.head_radius_mm);
      const int n_samples = std::max(1, static_cast<int>(std::ceil(p.head_length_mm / step)));
      double worst = 1e300;
      for (int k = 0; k <= n_samples; ++k) {
        const Eigen::Vector3d c = a0 + (a1 - a0) * (double(k) / n_samples);
        for (const Neighbour& nb : index.radius(c, std::sqrt(reach * reach + 0.25 * step * step))) {
          const double d = segment_distance(cloud.positions[nb.index].cast<double>(), a0, a1) - p.head_radius_mm;
          worst = std::min(worst, d);
        }
      }
      if (worst < p.clearance_mm)
        v.push_back({i, "clearance", fmt::format("a scan point is {:.1f} mm from the laser head (clearance {} mm)", worst,
                                                 p.clearance_mm)});
      else if (model) {
        // The head's body against the part's surface model, where the scan may have no point.
        const double mworst = head_model_clearance(*model, a0, -t.tool_axis(), p.head_length_mm, p.head_radius_mm);
        if (mworst < p.clearance_mm)
          v.push_back({i, "clearance",
                       mworst < -p.head_radius_mm
                           ? fmt::format("the laser head is inside the part ({:.1f} mm behind its surface)",
                                         -(mworst + p.head_radius_mm))
                           : fmt::format("the part surface is {:.1f} mm from the laser head (clearance {} mm)", mworst,
                                         p.clearance_mm)});
      }
      if (p.workspace) {
        for (const Eigen::Vector3d& q : {Eigen::Vector3d(part_to_robot * t.position), Eigen::Vector3d(part_to_robot * t.focus)}) {
          if ((q.array() < p.workspace->min.array()).any() || (q.array() > p.workspace->max.array()).any()) {
            v.push_back({i, "workspace", fmt::format("({:.1f}, {:.1f}, {:.1f}) mm is outside the workspace box", q.x(),
                                                     q.y(), q.z())});
            break;
          }
        }
      }
    }
  });
  SafetyReport rep;
  rep.targets = ts.size();
  for (auto& v : per)
    for (auto& x : v) rep.violations.push_back(std::move(x));
  return rep;
}

}  // namespace cleanpath
