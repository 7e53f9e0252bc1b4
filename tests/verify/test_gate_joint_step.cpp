// Issue 14, item 3: no joint jump under the laser. The safety gate refuses a laser-on move that steps
// any joint by more than robot.max_joint_step_deg (a unit test of check_plan with negative
// controls), and the whole job in the sample cell that showed it (the part 2.2 m from the base, the
// head 30 deg off the flange axis) ends with no such move, or with the gate refusing it. The steps
// are measured here from the joints of the plan, not taken from the planner's own figures.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/robot/calibration.hpp"
#include "cleanpath/verify/validation.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = std::numbers::pi;

// A target 1 m from the only scan point, so nothing but the robot checks can fire.
Target target_at(double x, bool laser) {
  Target t;
  t.focus = Eigen::Vector3d(x, 0, 0);
  t.position = t.focus + Eigen::Vector3d(0, 0, 300);
  t.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()));  // tool z = -z
  t.kind = TargetKind::transition;
  t.laser = laser;
  t.speed_mm_s = 50;
  return t;
}

struct Case {
  bool laser;
  double step_deg;
  int joint;  // 0-based
};

struct Gate {
  PointCloud cloud;
  NeighbourIndex index;
  Path path;
  std::vector<TargetRobotCheck> robot;
  explicit Gate(const std::vector<Case>& cases) : cloud(one_point()), index(cloud) {
    for (std::size_t i = 0; i < cases.size(); ++i) {
      path.targets.push_back(target_at(10.0 * static_cast<double>(i), cases[i].laser));
      TargetRobotCheck c;
      c.step_deg = cases[i].step_deg;
      c.step_joint = cases[i].joint;
      c.laser_on = cases[i].laser;
      robot.push_back(c);
    }
  }
  SafetyReport check(const SafetyParams& p) const {
    return check_plan(cloud, index, path, {}, {}, robot, Eigen::Isometry3d::Identity(), p);
  }
  static PointCloud one_point() {
    PointCloud c;
    c.positions.emplace_back(0.0f, 0.0f, -1000.0f);
    return c;
  }
};

std::vector<Violation> of_check(const SafetyReport& r, const std::string& check) {
  std::vector<Violation> out;
  for (const Violation& v : r.violations)
    if (v.check == check) out.push_back(v);
  return out;
}

TEST(GateJointStep, LaserOnStepAboveTheLimitIsRefusedBelowAndLaserOffAreNot) {
  // 0: the first target (no move into it); 1: laser on, J4 30.1 deg; 2: laser on, J6 29.9 deg;
  // 3: laser off, J4 200 deg (a reorientation with the laser off); 4: laser on, exactly the limit.
  const Gate g({{false, 0, -1}, {true, 30.1, 3}, {true, 29.9, 5}, {false, 200, 3}, {true, 30.0, 0}});
  SafetyParams p;
  p.max_joint_step_deg = 30;
  const SafetyReport r = g.check(p);
  const auto v = of_check(r, "joint_step");
  ASSERT_EQ(v.size(), 1u) << r.summary();
  EXPECT_EQ(v[0].target, 1u);
  EXPECT_NE(v[0].detail.find("J4"), std::string::npos) << v[0].detail;
  EXPECT_NE(v[0].detail.find("30.1 deg"), std::string::npos) << v[0].detail;
  EXPECT_NE(v[0].detail.find("laser-on"), std::string::npos) << v[0].detail;
  EXPECT_NE(v[0].detail.find("limit 30 deg"), std::string::npos) << v[0].detail;
  EXPECT_EQ(r.violations.size(), 1u) << r.summary();  // nothing else fires on these targets
  EXPECT_FALSE(r.ok());
}

TEST(GateJointStep, TheLimitComesFromTheParameters) {
  const Gate g({{false, 0, -1}, {true, 29.9, 5}, {false, 200, 3}});
  SafetyParams p;
  p.max_joint_step_deg = 30;
  EXPECT_TRUE(g.check(p).ok()) << g.check(p).summary();
  p.max_joint_step_deg = 10;
  const auto v = of_check(g.check(p), "joint_step");
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].target, 1u);
  EXPECT_NE(v[0].detail.find("J6"), std::string::npos) << v[0].detail;
  // Without robot results (no calibration) there is nothing to judge.
  const SafetyReport none = check_plan(g.cloud, g.index, g.path, {}, {}, {}, Eigen::Isometry3d::Identity(), p);
  EXPECT_TRUE(none.ok()) << none.summary();
}

TEST(GateJointStep, EitherLaserFlagMakesTheMoveLaserOnAndAnUnmeasurableStepIsRefused) {
  Gate g({{false, 0, -1}, {false, 45, 3}, {true, 45, 3}, {true, NAN, 3}});
  g.path.targets[1].laser = true;  // the path fires the laser, the robot check did not say so
  g.robot[2].laser_on = true;
  g.path.targets[2].laser = false;  // the other way round
  SafetyParams p;
  const auto v = of_check(g.check(p), "joint_step");
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].target, 1u);
  EXPECT_EQ(v[1].target, 2u);
  EXPECT_EQ(v[2].target, 3u);
}

// ---- the whole job in the cell that showed it ----

/// The demo's cell (apps/cleanpath/cmd_demo.cpp): the paper's calibration matrix with the part axis
/// cell_x_mm in front of the robot base.
Eigen::Isometry3d cell_part_to_robot(double cell_x_mm) {
  return parse_matrix4({-0.999999, 0.00101104, 0.000331104, cell_x_mm, -0.00101122, -1, 0.000034034, -0.0950298,
                        0.000331193, 0.000033379, 1, 25.4204, 0, 0, 0, 1},
                       "the sample cell");
}

struct Step {
  double deg = 0;
  int joint = -1;
};

/// The largest joint change of the move ending at each target, from the joints: consecutive
/// reachable targets of the same region (the part is turned between regions, each region's routine
/// starts with its own approach).
std::vector<Step> measured_steps(const JobResult& r) {
  const auto& ts = r.plan.path.targets;
  const auto& reach = r.robot->reach;
  std::vector<Step> out(ts.size());
  std::ptrdiff_t prev = -1;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    if (!reach[i].reachable) continue;
    if (prev >= 0 && ts[static_cast<std::size_t>(prev)].region == ts[i].region) {
      for (int j = 0; j < 6; ++j) {
        const double d = std::abs(reach[i].joints[j] - reach[static_cast<std::size_t>(prev)].joints[j]) * 180 / kPi;
        if (d > out[i].deg) out[i] = {d, j};
      }
    }
    prev = static_cast<std::ptrdiff_t>(i);
  }
  return out;
}

struct CellRun {
  JobResult result;
  std::vector<Step> steps;
  std::size_t laser_on_moves = 0, over = 0;  // laser-on moves, and those stepping a joint past the limit
  double largest_on = 0;
};

/// A full scan (the whole surface, apex included: 150 k points of the 1200 x 900 mm ogive) planned
/// in the 2.2 m cell with the 30 deg head. Checks that every laser-on move above the step limit is
/// refused by the gate, and that the gate refuses nothing else.
CellRun run_cell(int max_regions) {
  SynthParams sp;
  sp.points = 150000;
  sp.seed = 1;
  const SynthResult scan = synth_radome(sp);
  JobConfig job;
  job.tool.mount_tilt_deg = 30;
  job.robot.scan_to_robot = cell_part_to_robot(2200) * scan.truth.pose.inverse();
  job.robot.max_regions = max_regions;
  CellRun c;
  c.result = run_pipeline(scan.cloud, job, "synth");
  const JobResult& r = c.result;
  EXPECT_TRUE(r.robot.has_value());
  if (!r.robot) return c;
  const auto& ts = r.plan.path.targets;
  c.steps = measured_steps(r);
  std::set<std::size_t> refused;
  for (const Violation& v : r.safety.violations)
    if (v.check == "joint_step") refused.insert(v.target);
  const double limit = job.robot.max_joint_step_deg;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    if (!ts[i].laser) continue;
    ++c.laser_on_moves;
    c.largest_on = std::max(c.largest_on, c.steps[i].deg);
    if (c.steps[i].deg > limit) {
      ++c.over;
      EXPECT_TRUE(refused.count(i)) << "target " << i << ": J" << c.steps[i].joint + 1 << " steps " << c.steps[i].deg
                                    << " deg on a laser-on move and the gate let it through";
    }
  }
  for (std::size_t i : refused) EXPECT_TRUE(ts[i].laser && c.steps[i].deg > limit) << i;
  EXPECT_GT(c.laser_on_moves, 1000u);  // the plan cleans (not a degenerate pass)
  // The reported largest steps count every move (jumps included): they are the measured ones.
  double largest = 0;
  for (const Step& s : c.steps) largest = std::max(largest, s.deg);
  EXPECT_NEAR(r.robot->max_step_deg, largest, 1e-9);
  EXPECT_NEAR(r.robot->max_step_laser_on_deg, c.largest_on, 1e-9);
  return c;
}

TEST(GateJointStep, TiltedHeadInTheTwoMetreCellHasNoJointJumpUnderTheLaser) {
  const CellRun c = run_cell(JobConfig{}.robot.max_regions);
  ASSERT_TRUE(c.result.robot.has_value());
  // The planner avoids them: every target reachable, no laser-on move above the limit.
  EXPECT_DOUBLE_EQ(c.result.robot->reachable_fraction, 1.0);
  EXPECT_EQ(c.over, 0u) << "largest laser-on joint step " << c.largest_on << " deg";
  EXPECT_EQ(c.result.robot->laser_on_jumps, 0);
  EXPECT_TRUE(c.result.safety.ok()) << c.result.safety.summary();
}

// With at most 8 regions (the old default) no region count avoids the wrist passing its singularity
// on the ring next to the apex: the jumps stay on laser-on moves and the gate must refuse them.
TEST(GateJointStep, TheSameCellWithTooFewRegionsIsRefused) {
  const CellRun c = run_cell(8);
  ASSERT_TRUE(c.result.robot.has_value());
  EXPECT_GT(c.over, 0u) << "the case no longer shows the jump: the negative control tests nothing";
  EXPECT_EQ(static_cast<std::size_t>(c.result.robot->laser_on_jumps), c.over);
  EXPECT_FALSE(c.result.safety.ok());
}

}  // namespace
}  // namespace cleanpath
