// solve_path: a cleaning ring around a cylinder in front of the robot is reachable and continuous
// in one configuration; the free roll keeps a pose inside the limits; unreachable targets are
// reported, not crashed on; same result for 1 and 2 threads.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/parallel.hpp"
#include "cleanpath/robot/kinematics.hpp"
#include "cleanpath/robot/reachability.hpp"

namespace cleanpath::test {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

Eigen::Isometry3d translation(double x, double y, double z) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

// A laser head with its focal point 500 mm out along the flange axis (post/program.hpp ToolData).
const Eigen::Isometry3d kTool = translation(0, 0, 500);

// TCP targets on a ring of radius `r` around a vertical cylinder axis at (cx, 0), at height z,
// azimuth phi from phi0 to phi1 (deg): tool z = -n (beam into the surface), tool x along travel.
std::vector<Eigen::Isometry3d> ring(double cx, double r, double z, double phi0, double phi1, double step) {
  std::vector<Eigen::Isometry3d> out;
  for (double phi = phi0; phi <= phi1 + 1e-9; phi += step) {
    const double a = phi * kDeg;
    const Eigen::Vector3d n(std::cos(a), std::sin(a), 0);
    const Eigen::Vector3d x(-std::sin(a), std::cos(a), 0);
    const Eigen::Vector3d tz = -n;
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear().col(0) = x;
    t.linear().col(1) = tz.cross(x);
    t.linear().col(2) = tz;
    t.translation() = Eigen::Vector3d(cx, 0, z) + r * n;
    out.push_back(t);
  }
  return out;
}

// Every reachable target: FK of its joints with the tool gives the target turned by its roll
// (position 1e-6 mm, orientation 1e-9 rad), in limits, |J5| >= min, cfx = the configuration.
void expect_solution_valid(const RobotModel& robot, const std::vector<Eigen::Isometry3d>& targets,
                           const ReachResult& res, const ReachParams& p,
                           const Eigen::Isometry3d& tool = kTool) {
  ASSERT_EQ(res.targets.size(), targets.size());
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const TargetReach& t = res.targets[i];
    if (!t.reachable) continue;
    const Eigen::Isometry3d want = targets[i] * Eigen::AngleAxisd(t.roll_rad, Eigen::Vector3d::UnitZ());
    const Eigen::Isometry3d got = forward(robot, t.joints) * tool;
    EXPECT_LT((got.translation() - want.translation()).norm(), 1e-6) << i;
    EXPECT_LT(Eigen::AngleAxisd(got.linear().transpose() * want.linear()).angle(), 1e-9) << i;
    // The beam axis is the planned one whatever the roll.
    EXPECT_LT((got.linear().col(2) - targets[i].linear().col(2)).norm(), 1e-9) << i;
    EXPECT_TRUE(within_limits(robot, t.joints)) << i;
    EXPECT_GE(t.j5_deg, p.min_j5_deg) << i;
    EXPECT_LE(std::abs(t.roll_rad), p.roll_range_deg * kDeg + 1e-12) << i;
    EXPECT_EQ(abb_confdata(robot, t.joints)[3], res.configuration) << i;
    EXPECT_NEAR(t.limit_margin_deg, limit_margin(robot, t.joints) / kDeg, 1e-9);
  }
}

TEST(Reachability, RingAroundACylinderInFrontIsReachableAndContinuous) {
  const ReachParams p;
  for (const auto& robot : robot_models()) {
    SCOPED_TRACE(robot.name);
    // Cylinder r = 400 mm with its axis 2.4 m in front of the base; the robot-facing 120 degrees
    // of a ring 1 m high, a target every 2 degrees (14 mm of arc).
    const auto targets = ring(2400, 400, 1000, 120, 240, 2);
    const ReachResult res = solve_path(robot, kTool, targets, p);
    EXPECT_EQ(res.reachable_fraction, 1.0) << res.note;
    EXPECT_EQ(res.jumps, 0) << res.note;
    EXPECT_GE(res.configuration, 0);
    expect_solution_valid(robot, targets, res, p);
    // Continuity: no joint moves more than the step limit between consecutive targets, and the
    // reported largest step is the measured one.
    double biggest = 0;
    for (std::size_t i = 1; i < targets.size(); ++i) {
      EXPECT_FALSE(res.targets[i].jump_before);
      for (int j = 0; j < 6; ++j) biggest = std::max(biggest, std::abs(res.targets[i].joints[j] - res.targets[i - 1].joints[j]));
    }
    EXPECT_LE(biggest, p.max_joint_step_deg * kDeg);
    EXPECT_NEAR(res.max_step_deg, biggest / kDeg, 1e-9);
    // A 2 degree move around the ring turns the tool by 2 degrees: a smooth solution moves no
    // joint much more than that (J1 follows the azimuth seen from the base at a fraction of it).
    EXPECT_LT(res.max_step_deg, 6.0) << res.note;
    double min_j5 = 1e9, min_margin = 1e9;
    for (const auto& t : res.targets) {
      min_j5 = std::min(min_j5, t.j5_deg);
      min_margin = std::min(min_margin, t.limit_margin_deg);
    }
    EXPECT_EQ(res.min_j5_deg, min_j5);
    EXPECT_EQ(res.min_limit_margin_deg, min_margin);
    EXPECT_GT(min_margin, 0.0);
  }
}

TEST(Reachability, UnreachableTargetIsReportedNotFatal) {
  const auto& robot = robot_model("IRB6700-200/2.60");
  const ReachParams p;
  auto targets = ring(2400, 400, 1000, 150, 210, 3);
  const std::size_t bad = targets.size() / 2;
  targets[bad] = translation(5000, 0, 1000) * Eigen::Isometry3d(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()));
  const ReachResult res = solve_path(robot, kTool, targets, p);
  EXPECT_FALSE(res.targets[bad].reachable);
  for (std::size_t i = 0; i < targets.size(); ++i) EXPECT_EQ(res.targets[i].reachable, i != bad) << i;
  EXPECT_DOUBLE_EQ(res.reachable_fraction, static_cast<double>(targets.size() - 1) / static_cast<double>(targets.size()));
  EXPECT_EQ(res.jumps, 0) << res.note;
  expect_solution_valid(robot, targets, res, p);

  // Alone, 5 m away: nothing reachable, a note, no configuration.
  const ReachResult none = solve_path(robot, kTool, {targets[bad]}, p);
  EXPECT_EQ(none.reachable_fraction, 0.0);
  EXPECT_EQ(none.configuration, -1);
  EXPECT_FALSE(none.targets[0].reachable);
  EXPECT_FALSE(none.note.empty());
  // No targets at all.
  EXPECT_EQ(solve_path(robot, kTool, {}, p).targets.size(), 0u);
}

// A head whose beam is tilted 30 degrees from the flange axis: rolling about the beam swings the
// flange axis on a 30 degree cone, so J5 changes with the roll. The target is built from an
// in-limit pose (J5 = 100 deg) turned half a revolution about the beam, where J5 would be about
// 160 deg (beyond 130): only rolling back makes it reachable.
TEST(Reachability, RollKeepsATargetInsideTheLimits) {
  const auto& robot = robot_model("IRB6700-200/2.60");
  const Eigen::Isometry3d tool = translation(0, 0, 400) * Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitY());
  const Joints good = joints_from_deg({0, 20, 10, 0, 100, 0});
  ASSERT_TRUE(within_limits(robot, good));
  const Eigen::Isometry3d target = forward(robot, good) * tool * Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ());
  // Precondition: at roll 0 no solution is inside the limits.
  bool any_at_zero = false;
  for (const auto& q : inverse(robot, target * tool.inverse())) any_at_zero |= within_limits(robot, q);
  ASSERT_FALSE(any_at_zero);

  ReachParams fixed;
  fixed.roll_range_deg = 0;
  EXPECT_FALSE(solve_path(robot, tool, {target}, fixed).targets[0].reachable);
  const ReachParams p;
  const ReachResult res = solve_path(robot, tool, {target}, p);
  ASSERT_TRUE(res.targets[0].reachable) << res.note;
  EXPECT_GT(std::abs(res.targets[0].roll_rad), 30 * kDeg);
  expect_solution_valid(robot, {target}, res, p, tool);
}

TEST(Reachability, StepLimitForcesAJumpWhenNothingElseWorks) {
  const auto& robot = robot_model("IRB6700-200/2.60");
  ReachParams p;
  p.max_joint_step_deg = 5;
  // Two targets 60 degrees apart around the ring: every joint path between them moves J1 or the
  // wrist by more than 5 degrees.
  const auto a = ring(2400, 400, 1000, 150, 150, 1);
  const auto b = ring(2400, 400, 1000, 210, 210, 1);
  const ReachResult res = solve_path(robot, kTool, {a[0], b[0]}, p);
  EXPECT_EQ(res.reachable_fraction, 1.0);
  EXPECT_EQ(res.jumps, 1);
  EXPECT_EQ(res.laser_on_jumps, 1);  // no laser flags: every move counts as laser-on
  EXPECT_TRUE(res.targets[1].jump_before);
  // The largest step counts the jump: it is the measured one, above the limit.
  double step = 0;
  for (int j = 0; j < 6; ++j) step = std::max(step, std::abs(res.targets[1].joints[j] - res.targets[0].joints[j]) / kDeg);
  EXPECT_GT(step, p.max_joint_step_deg);
  EXPECT_NEAR(res.max_step_deg, step, 1e-9);
  EXPECT_NEAR(res.targets[1].step_deg, step, 1e-9);
  EXPECT_NEAR(res.max_step_laser_on_deg, step, 1e-9);
  EXPECT_EQ(res.max_step_laser_off_deg, 0.0);
}

// A tool turning on the spot about its own beam, 10 deg per target, 900 deg in all (roll freedom
// off): with a straight head that is J6 alone, and J6's 720 deg of travel (+-360) cannot take it,
// so one J6 unwinding (a jump of 360 +- 10 deg) is forced somewhere. Where is a free choice for any
// move between the 18th and the 72nd; the programme must put it on the one laser-off move.
struct SpinCase {
  std::vector<Eigen::Isometry3d> targets;
  ReachParams params;
};
SpinCase spin_on_the_spot() {
  SpinCase c;
  const auto& robot = robot_model("IRB6700-200/2.60");
  const Eigen::Isometry3d start = forward(robot, joints_from_deg({0, 20, 10, 0, 60, 0})) * kTool;
  for (int k = 0; k <= 90; ++k) c.targets.push_back(start * Eigen::AngleAxisd(10.0 * k * kDeg, Eigen::Vector3d::UnitZ()));
  c.params.roll_range_deg = 0;
  return c;
}

TEST(Reachability, ForcedJumpGoesOnTheLaserOffMove) {
  const auto& robot = robot_model("IRB6700-200/2.60");
  const SpinCase c = spin_on_the_spot();
  const std::size_t n = c.targets.size();
  for (const std::size_t off : {std::size_t{30}, std::size_t{60}}) {
    SCOPED_TRACE(off);
    std::vector<bool> laser(n, true);
    laser[0] = false;    // the approach
    laser[off] = false;  // one laser-off move in the middle (a layer transition)
    const ReachResult res = solve_path(robot, kTool, c.targets, c.params, laser);
    ASSERT_EQ(res.reachable_fraction, 1.0) << res.note;
    expect_solution_valid(robot, c.targets, res, c.params);
    EXPECT_EQ(res.jumps, 1) << res.note;
    EXPECT_EQ(res.laser_on_jumps, 0) << res.note;
    for (std::size_t i = 1; i < n; ++i) {
      double step = 0;
      for (int j = 0; j < 6; ++j) step = std::max(step, std::abs(res.targets[i].joints[j] - res.targets[i - 1].joints[j]) / kDeg);
      EXPECT_NEAR(res.targets[i].step_deg, step, 1e-9) << i;
      EXPECT_EQ(res.targets[i].laser_on, bool(laser[i])) << i;
      if (i == off) {
        EXPECT_TRUE(res.targets[i].jump_before);
        EXPECT_EQ(res.targets[i].step_joint, 5);  // J6 unwinds
        EXPECT_NEAR(step, 360.0, 10.0 + 1e-6);
      } else {
        EXPECT_FALSE(res.targets[i].jump_before) << i;
        EXPECT_LE(step, c.params.max_joint_step_deg) << i;  // every laser-on move within the limit
      }
    }
    EXPECT_GT(res.max_step_deg, 349.0);
    EXPECT_LE(res.max_step_laser_on_deg, c.params.max_joint_step_deg);
    EXPECT_EQ(res.max_step_laser_off_deg, res.max_step_deg);
    EXPECT_NE(res.note.find("laser-off"), std::string::npos) << res.note;
  }
  // Negative control: without flags (every move laser-on) the same jump is laser-on.
  const ReachResult all_on = solve_path(robot, kTool, c.targets, c.params);
  EXPECT_EQ(all_on.jumps, 1);
  EXPECT_EQ(all_on.laser_on_jumps, 1);
  EXPECT_GT(all_on.max_step_laser_on_deg, c.params.max_joint_step_deg);
}

// A laser-off move outside the window where the unwinding fits (the 5th): a laser-on jump cannot
// be avoided by it, and two laser-off jumps would not help either (the second window is the same),
// so the programme still takes one jump and reports it as laser-on.
TEST(Reachability, UnavoidableLaserOnJumpIsReportedAsSuch) {
  const auto& robot = robot_model("IRB6700-200/2.60");
  const SpinCase c = spin_on_the_spot();
  std::vector<bool> laser(c.targets.size(), true);
  laser[5] = false;
  const ReachResult res = solve_path(robot, kTool, c.targets, c.params, laser);
  ASSERT_EQ(res.reachable_fraction, 1.0) << res.note;
  EXPECT_EQ(res.laser_on_jumps, 1) << res.note;
  EXPECT_GT(res.max_step_laser_on_deg, c.params.max_joint_step_deg);
  EXPECT_NE(res.note.find("1 on laser-on moves"), std::string::npos) << res.note;
}

TEST(Reachability, LaserFlagsOfTheWrongSizeAreAnError) {
  const auto& robot = robot_model("IRB6700-200/2.60");
  const SpinCase c = spin_on_the_spot();
  EXPECT_THROW(solve_path(robot, kTool, c.targets, c.params, std::vector<bool>(3, true)), Error);
}

TEST(Reachability, RollSamplesIncludeZeroAndCountAFullTurnOnce) {
  ReachParams p;
  auto s = roll_samples(p);
  EXPECT_EQ(s.size(), 72u);
  EXPECT_NEAR(s.front(), -kPi, 1e-12);
  EXPECT_NE(std::find(s.begin(), s.end(), 0.0), s.end());
  p.roll_range_deg = 12;
  s = roll_samples(p);
  EXPECT_EQ(s.size(), 5u);  // -10 -5 0 5 10
  p.roll_range_deg = 0;
  EXPECT_EQ(roll_samples(p), std::vector<double>{0.0});
}

TEST(Reachability, BadParametersAreErrors) {
  const auto& robot = robot_model("IRB6700-200/2.60");
  ReachParams p;
  p.max_joint_step_deg = 0;
  EXPECT_THROW(solve_path(robot, kTool, {}, p), Error);
  p = {};
  p.min_j5_deg = -1;
  EXPECT_THROW(solve_path(robot, kTool, {}, p), Error);
  p = {};
  p.roll_step_deg = 0.01;
  EXPECT_THROW(solve_path(robot, kTool, {}, p), Error);
}

TEST(Reachability, SameResultForOneAndTwoThreads) {
  const auto& robot = robot_model("IRB6700-235/2.65");
  const auto targets = ring(2400, 400, 1000, 130, 230, 1);
  set_thread_count(1);
  const ReachResult a = solve_path(robot, kTool, targets, {});
  set_thread_count(2);
  const ReachResult b = solve_path(robot, kTool, targets, {});
  set_thread_count(0);
  ASSERT_EQ(a.targets.size(), b.targets.size());
  for (std::size_t i = 0; i < a.targets.size(); ++i) {
    EXPECT_EQ(a.targets[i].joints, b.targets[i].joints);
    EXPECT_EQ(a.targets[i].roll_rad, b.targets[i].roll_rad);
  }
  EXPECT_EQ(a.note, b.note);
}

}  // namespace
}  // namespace cleanpath::test
