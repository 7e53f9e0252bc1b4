#include "cleanpath/job/pipeline.hpp"

#include <chrono>
#include <cmath>

#include "cleanpath/align/align.hpp"
#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace {
double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

PlanParams effective_plan_params(const JobConfig& job) {
  PlanParams p = job.plan;
  p.process.line_mm = job.segment.h_mm;
  p.process.field_w_mm = job.segment.w_mm;
  return p;
}

JobResult run_pipeline(const PointCloud& scan, const JobConfig& job, const std::string& scan_name) {
  using Clock = std::chrono::steady_clock;
  // Every parameter first: a bad value stops before any work.
  validate(job.preprocess);
  validate(job.segment);
  const PlanParams plan_params = effective_plan_params(job);
  validate(plan_params);
  if (scan.empty()) fail(scan_name, "the scan has no points");

  JobResult r;
  r.scan_name = scan_name;
  r.scan_points = scan.size();
  r.pre = preprocess(scan, job.preprocess);
  r.stages = r.pre.stages;

  auto t0 = Clock::now();
  r.frame = align(r.pre.cloud, job.align);
  r.part = to_part_frame(r.pre.cloud, r.frame);
  r.stages.push_back({"align", r.pre.cloud.size(), r.part.size(), since(t0)});

  t0 = Clock::now();
  r.slices = segment(r.part, job.segment);
  r.stages.push_back({"segment", r.part.size(), r.slices.slices.size(), since(t0)});

  t0 = Clock::now();
  r.index = std::make_unique<NeighbourIndex>(r.part);
  r.plan = plan_path(r.part, *r.index, r.slices, plan_params);
  r.stages.push_back({"plan", r.slices.slices.size(), r.plan.path.targets.size(), since(t0)});

  r.robot_setup = robot_setup(job, r.frame);
  r.part_to_robot = r.robot_setup.part_to_robot;
  if (job.robot.scan_to_robot) {
    t0 = Clock::now();
    RegionsResult reg = plan_regions(r.plan.points, r.part, *r.index, r.slices, plan_params, r.robot_setup);
    r.plan = reg.plan;
    r.robot = std::move(reg);
    r.stages.push_back({"robot", r.plan.path.targets.size(), r.robot->ranges.size(), since(t0)});
  }

  t0 = Clock::now();
  CoverageParams cp;
  cp.mode = plan_params.process.mode;
  cp.line_mm = plan_params.process.line_mm;
  cp.field_w_mm = plan_params.process.field_w_mm;
  cp.focal_depth_mm = plan_params.process.laser.focal_depth_mm;
  cp.max_incidence_rad = plan_params.process.laser.max_incidence_rad;
  cp.focal_mm = plan_params.focal_mm;
  cp.normal_k = plan_params.points.normal_k;
  r.coverage = simulate_coverage(r.part, *r.index, r.plan.path, cp);
  std::vector<std::size_t> n(r.slices.layers.size(), 0), c(r.slices.layers.size(), 0);
  for (std::size_t i = 0; i < r.part.size(); ++i) {
    const auto layer = static_cast<std::size_t>(r.slices.slices[static_cast<std::size_t>(r.slices.point_slice[i])].layer);
    ++n[layer];
    if (r.coverage.count[i] > 0) ++c[layer];
  }
  for (std::size_t l = 0; l < n.size(); ++l) r.layer_coverage.push_back(n[l] ? double(c[l]) / double(n[l]) : 0.0);

  std::vector<TargetRobotCheck> rc;
  if (r.robot) {
    const RobotModel& model = robot_model(r.robot_setup.model);
    const auto& ts = r.plan.path.targets;
    // The joint step of each move, measured here from the joints the program will run (not taken
    // from the solver's bookkeeping): from the previous reachable target of the same region (each
    // region is its own routine, the part is turned in between).
    const TargetReach* prev = nullptr;
    int prev_region = -1;
    for (std::size_t i = 0; i < r.robot->reach.size(); ++i) {
      const TargetReach& t = r.robot->reach[i];
      TargetRobotCheck c{t.reachable, !t.reachable || within_limits(model, t.joints)};
      c.laser_on = i < ts.size() && ts[i].laser;
      const int region = i < ts.size() ? ts[i].region : 0;
      if (t.reachable) {
        if (prev && region == prev_region) {
          for (int j = 0; j < 6; ++j) {
            const double d = std::abs(t.joints[j] - prev->joints[j]) * 180 / 3.14159265358979323846;
            if (d > c.step_deg) c.step_deg = d, c.step_joint = j;
          }
        }
        prev = &t;
        prev_region = region;
      }
      rc.push_back(c);
    }
  }
  r.safety = check_plan(r.part, *r.index, r.plan.path, r.coverage.target_standoff_mm, r.coverage.target_incidence_deg, rc,
                        r.part_to_robot, safety_params(job));
  r.stages.push_back({"verify", r.plan.path.targets.size(), r.safety.violations.size(), since(t0)});
  return r;
}

RobotSetup robot_setup(const JobConfig& job, const Frame& frame) {
  RobotSetup s;
  s.model = job.robot.model;
  if (job.robot.scan_to_robot) s.part_to_robot = *job.robot.scan_to_robot * frame.scan_to_part.inverse();
  const ToolData t = tool_data(job);
  s.flange_to_tcp = Eigen::Isometry3d::Identity();
  s.flange_to_tcp.translation() = t.tcp_mm;
  s.flange_to_tcp.linear() = t.tcp_orientation.toRotationMatrix();
  s.reach.max_joint_step_deg = job.robot.max_joint_step_deg;
  s.reach.roll_step_deg = job.robot.roll_step_deg;
  s.reach.roll_range_deg = job.robot.roll_step_deg > 0 ? 180 : 0;
  s.regions = job.robot.regions;
  s.max_regions = job.robot.max_regions;
  return s;
}

ToolData tool_data(const JobConfig& job) {
  ToolData t;
  t.tcp_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(job.tool.mount_tilt_deg * 3.14159265358979323846 / 180,
                                                           Eigen::Vector3d::UnitY()));
  t.tcp_mm = job.tool.tcp_mm ? *job.tool.tcp_mm
                             : Eigen::Vector3d(t.tcp_orientation * Eigen::Vector3d(0, 0, job.tool.head_length_mm + job.plan.focal_mm));
  t.mass_kg = job.tool.mass_kg;
  t.cog_mm = Eigen::Vector3d(0, 0, 0.5 * job.tool.head_length_mm);
  return t;
}

SafetyParams safety_params(const JobConfig& job) {
  SafetyParams p;
  p.standoff_tol_mm = job.safety.standoff_tol_mm;
  p.max_incidence_rad = job.safety.max_incidence_deg * 3.14159265358979323846 / 180;
  p.head_radius_mm = job.tool.head_radius_mm;
  p.head_length_mm = job.tool.head_length_mm;
  p.clearance_mm = job.safety.clearance_mm;
  p.max_joint_step_deg = job.robot.max_joint_step_deg;
  if (job.safety.workspace) {
    const auto& w = *job.safety.workspace;
    p.workspace = WorkspaceBox{Eigen::Vector3d(w[0], w[1], w[2]), Eigen::Vector3d(w[3], w[4], w[5])};
  }
  return p;
}

}  // namespace cleanpath
