#include "cleanpath/robot/regions.hpp"

#include <fmt/format.h>

#include <cmath>
#include <tuple>
#include <numbers>

#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;

Eigen::Isometry3d rot_z(double a) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return t;
}

Eigen::Isometry3d pose_of(const Target& t) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = t.orientation.toRotationMatrix();
  p.translation() = t.focus;
  return p;
}

/// The reachability of every target of r.plan, region by region, and its statistics (r's reach,
/// jumps, steps, margins, per-region notes); returns the number of reachable targets.
std::size_t solve_reach(RegionsResult& r, const RobotSetup& setup, const RobotModel& model) {
  std::size_t reachable = 0;
  r.jumps = r.laser_on_jumps = 0;
  r.max_step_deg = r.max_step_laser_on_deg = r.max_step_laser_off_deg = 0;
  const auto& ts = r.plan.path.targets;
  r.reach.assign(ts.size(), {});
  r.min_j5_deg = 1e300;
  r.min_limit_margin_deg = 1e300;
  for (std::size_t reg = 0; reg < r.ranges.size(); ++reg) {
    std::vector<std::size_t> idx;
    std::vector<Eigen::Isometry3d> poses;
    std::vector<bool> laser;  // the move ending at the target is laser-on: no jump there (issue 14)
    for (std::size_t i = 0; i < ts.size(); ++i)
      if (ts[i].region == static_cast<int>(reg))
        idx.push_back(i), poses.push_back(r.tcp_in_base(i)), laser.push_back(ts[i].laser);
    if (idx.empty()) continue;
    const ReachResult rr = solve_path(model, setup.flange_to_tcp, poses, setup.reach, laser);
    for (std::size_t k = 0; k < idx.size(); ++k) {
      r.reach[idx[k]] = rr.targets[k];
      if (rr.targets[k].reachable) ++reachable;
    }
    r.jumps += rr.jumps;
    r.laser_on_jumps += rr.laser_on_jumps;
    r.max_step_deg = std::max(r.max_step_deg, rr.max_step_deg);
    r.max_step_laser_on_deg = std::max(r.max_step_laser_on_deg, rr.max_step_laser_on_deg);
    r.max_step_laser_off_deg = std::max(r.max_step_laser_off_deg, rr.max_step_laser_off_deg);
    if (rr.configuration >= 0) {
      r.min_j5_deg = std::min(r.min_j5_deg, rr.min_j5_deg);
      r.min_limit_margin_deg = std::min(r.min_limit_margin_deg, rr.min_limit_margin_deg);
    }
    if (!rr.note.empty()) r.notes.push_back(fmt::format("region {}: {}", reg + 1, rr.note));
  }
  if (r.min_j5_deg > 1e299) r.min_j5_deg = 0;
  if (r.min_limit_margin_deg > 1e299) r.min_limit_margin_deg = 0;
  r.reachable_fraction = ts.empty() ? 0.0 : double(reachable) / double(ts.size());
  return reachable;
}

struct Attempt {
  RegionsResult r;
  std::size_t reachable = 0;
};

Attempt attempt(int n, double facing, const std::vector<CleaningPoint>& points, const PointCloud& cloud,
                const NeighbourIndex& index, const Slices& slices, const PlanParams& pp, const RobotSetup& setup,
                const RobotModel& model) {
  Attempt a;
  RegionsResult& r = a.r;
  r.part_to_robot = setup.part_to_robot;
  if (n == 1) {
    r.ranges.push_back({0.0, kTwoPi});
    r.turn_rad.push_back(0.0);
  } else {
    const double w = kTwoPi / n;
    for (int k = 0; k < n; ++k) {
      double b = std::fmod(facing - w / 2 + k * w, kTwoPi);
      if (b < 0) b += kTwoPi;
      r.ranges.push_back({b, b + w});
      r.turn_rad.push_back(std::remainder(-k * w, kTwoPi));
    }
  }
  r.plan = plan_from_points(points, cloud, index, slices, pp, r.ranges);
  a.reachable = solve_reach(r, setup, model);
  return a;
}

/// The notes on a solved plan: unreachable targets, joint jumps, the regions.
void summary_notes(RegionsResult& r, std::size_t reachable, const RobotSetup& setup, const RobotModel& model) {
  const int hi = setup.regions > 0 ? setup.regions : setup.max_regions;
  if (r.reachable_fraction < 1.0)
    r.notes.push_back(fmt::format("{} of {} targets are not reachable by the {} with up to {} regions",
                                  r.plan.path.targets.size() - reachable, r.plan.path.targets.size(), model.name,
                                  hi));
  if (r.laser_on_jumps > 0)
    r.notes.push_back(fmt::format("{} joint jump{} above {} deg on laser-on moves (best of up to {} regions, {} kept): "
                                  "the safety gate refuses them",
                                  r.laser_on_jumps, r.laser_on_jumps == 1 ? "" : "s", setup.reach.max_joint_step_deg, hi,
                                  r.ranges.size()));
  else if (r.jumps > 0)
    r.notes.push_back(fmt::format("{} joint jump{} above {} deg, all on laser-off moves: the robot reorients the "
                                  "tool there with the laser off",
                                  r.jumps, r.jumps == 1 ? "" : "s", setup.reach.max_joint_step_deg));
  if (r.ranges.size() > 1)
    r.notes.push_back(fmt::format("{} regions of {:.1f} deg: the part is turned between them", r.ranges.size(),
                                  360.0 / static_cast<double>(r.ranges.size())));
}

}  // namespace

Eigen::Quaterniond commanded_orientation(const Eigen::Isometry3d& tcp, const TargetReach& reach) {
  Eigen::Quaterniond q(tcp.linear());
  if (reach.reachable && reach.roll_rad != 0) q = q * Eigen::AngleAxisd(reach.roll_rad, Eigen::Vector3d::UnitZ());
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;
  return q;
}

Eigen::Isometry3d RegionsResult::tcp_in_base(std::size_t i) const {
  const Target& t = plan.path.targets[i];
  return part_to_robot * rot_z(turn_rad[static_cast<std::size_t>(t.region)]) * pose_of(t);
}

RegionsResult plan_regions(const std::vector<CleaningPoint>& points, const PointCloud& cloud, const NeighbourIndex& index,
                           const Slices& slices, const PlanParams& pp, const RobotSetup& setup) {
  const RobotModel& model = robot_model(setup.model);
  if (setup.regions < 0 || setup.max_regions < 1) fail("robot.regions must be >= 0 and robot.max_regions >= 1");
  // The azimuth (part frame) that faces the robot: towards the robot base from the part axis.
  const Eigen::Vector3d base_in_part = setup.part_to_robot.inverse() * Eigen::Vector3d::Zero();
  const double facing = std::atan2(base_in_part.y(), base_in_part.x());
  Attempt best;
  bool have = false;
  const int lo = setup.regions > 0 ? setup.regions : 1;
  const int hi = setup.regions > 0 ? setup.regions : setup.max_regions;
  for (int n = lo; n <= hi; ++n) {
    Attempt a = attempt(n, facing, points, cloud, index, slices, pp, setup, model);
    const bool all = a.reachable == a.r.plan.path.targets.size() && a.r.jumps == 0;
    // Otherwise the best: most targets reachable, then fewest laser-on jumps (the gate refuses
    // them), then fewest jumps; the smallest count among equals.
    const auto rank = [](const Attempt& x) {
      return std::make_tuple(-static_cast<std::ptrdiff_t>(x.reachable), x.r.laser_on_jumps, x.r.jumps);
    };
    if (!have || rank(a) < rank(best)) best = std::move(a), have = true;
    if (all) break;
  }
  RegionsResult r = std::move(best.r);
  summary_notes(r, best.reachable, setup, model);
  return r;
}

void resolve_reach(RegionsResult& r, const RobotSetup& setup) {
  const RobotModel& model = robot_model(setup.model);
  r.notes.clear();
  const std::size_t reachable = solve_reach(r, setup, model);
  summary_notes(r, reachable, setup, model);
}

Program build_program(const RegionsResult& r, const RobotSetup& setup, const ToolData& tool, double travel_speed_mm_s,
                      const std::vector<std::string>& header) {
  const RobotModel& model = robot_model(setup.model);
  Program p;
  p.name = "cleanpath";
  p.robot_model = model.name;
  p.tool = tool;
  p.base_to_wobj = r.part_to_robot;
  p.travel_speed_mm_s = travel_speed_mm_s;
  p.header = header;
  const auto& ts = r.plan.path.targets;
  for (std::size_t reg = 0; reg < r.ranges.size(); ++reg) {
    Routine rt;
    rt.name = fmt::format("region_{}", reg + 1);
    rt.turn_deg = r.turn_rad[reg] * 180 / std::numbers::pi;
    // Turns are relative to the part's position for the previous region.
    if (reg > 0) rt.turn_deg = std::remainder(r.turn_rad[reg] - r.turn_rad[reg - 1], kTwoPi) * 180 / std::numbers::pi;
    for (std::size_t i = 0; i < ts.size(); ++i) {
      const Target& t = ts[i];
      if (t.region != static_cast<int>(reg)) continue;
      const Eigen::Isometry3d in_wobj = rot_z(r.turn_rad[reg]) * pose_of(t);
      ProgramTarget pt;
      pt.position = in_wobj.translation();
      const TargetReach& tr = r.reach[i];
      pt.orientation = commanded_orientation(in_wobj, tr);
      pt.joints_deg = joints_to_deg(tr.joints);
      pt.conf = abb_confdata(model, tr.joints);
      pt.speed_mm_s = t.speed_mm_s;
      pt.laser = t.laser;
      pt.fine = t.fine;
      pt.dwell_s = t.dwell_s;
      pt.kind = target_kind_name(t.kind);
      pt.layer = t.layer;
      rt.targets.push_back(pt);
    }
    if (!rt.targets.empty()) p.routines.push_back(std::move(rt));
  }
  return p;
}

}  // namespace cleanpath
