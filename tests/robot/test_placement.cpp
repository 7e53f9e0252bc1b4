// Placement search (issue 18 item 5) against its oracle, the whole job planned with the placement:
// the placement `search_placement` picks reaches every target with no laser-on jump when the
// pipeline plans it (robot.placement); a placement at 1.7 m in the demo's cell is reported
// unreachable, and the move `plan` advises, applied, reaches every target; the screen turns each
// target by its region's turn (without it no placement reaches round the part); bad files.
// One process for the file (tests/CMakeLists.txt): the tests share one scan and its plan.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "../support/test_support.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/parallel.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/robot/placement.hpp"

namespace cleanpath {
namespace {

/// The demo's sample radome (cmd_demo.cpp), at a quarter of its points.
const SynthResult& scan() {
  static const SynthResult s = [] {
    SynthParams p;
    p.shape.kind = RadomeShapeKind::tangent_ogive;
    p.shape.length_mm = 1200;
    p.shape.diameter_mm = 900;
    p.points = 150000;
    p.views = 4;
    p.noise_mm = 0.3;
    p.outliers = 0.01;
    p.holes = 2;
    p.pose = "random";
    p.seed = 1;
    return synth_radome(p);
  }();
  return s;
}

/// The demo's job: its head is mounted 30 deg off the flange axis; coverage not gated (a quarter of
/// the demo's points leaves small unscanned patches; reach is what is tested here).
JobConfig demo_job() {
  JobConfig job;
  job.tool.mount_tilt_deg = 30;
  job.safety.min_coverage = 0;
  return job;
}

/// The demo cell's placement with the part at distance d (cmd_demo.cpp: x = 2.2 m, base z 25 mm,
/// the part's x axis pointing back at the robot).
Eigen::Isometry3d demo_cell(double d) { return placement_transform({d, 25.4, 180, 0}); }

JobResult plan_at(const Eigen::Isometry3d& part_to_robot, const std::string& name) {
  JobConfig job = demo_job();
  job.robot.placement = part_to_robot;
  job.robot.placement_source = name;
  return run_pipeline(scan().cloud, job, "scan");
}

/// The geometry stages only (no robot frame), as `cleanpath place` runs them.
const JobResult& unplaced() {
  static const JobResult r = run_pipeline(scan().cloud, demo_job(), "scan");
  return r;
}

void expect_full_reach(const JobResult& r) {
  ASSERT_TRUE(r.robot.has_value());
  EXPECT_EQ(r.robot->reachable_fraction, 1.0);
  EXPECT_EQ(r.robot->laser_on_jumps, 0);
  for (const Violation& v : r.safety.violations) {
    EXPECT_NE(v.check, "reach") << v.detail;
    EXPECT_NE(v.check, "joint_step") << v.detail;
  }
}

TEST(Placement, TheParametrisationGivesTheDemoCell) {
  // cmd_demo.cpp's matrix (the paper's, orthonormalised, moved to x = 2.2 m).
  Eigen::Matrix4d demo;
  demo << -0.999999, 0.00101104, 0.000331104, 2200, -0.00101122, -1, 0.000034034, -0.0950298, 0.000331193, 0.000033379, 1,
      25.4204, 0, 0, 0, 1;
  const Eigen::Isometry3d p = demo_cell(2200);
  EXPECT_LT((p.translation() - demo.topRightCorner<3, 1>()).norm(), 0.2);          // mm
  EXPECT_LT((p.linear() - demo.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(), 2e-3);  // ~0.1 deg
  // The part's base centre is d from axis 1 and its axis vertical at any azimuth and turn.
  const Eigen::Isometry3d q = placement_transform({1900, -300, 45, 30});
  EXPECT_NEAR(q.translation().head<2>().norm(), 1900, 1e-9);
  EXPECT_NEAR(q.translation().z(), -300, 1e-9);
  EXPECT_NEAR(std::atan2(q.translation().y(), q.translation().x()) * 180 / std::numbers::pi, 30, 1e-9);
  EXPECT_NEAR((q.linear() * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ()).norm(), 0, 1e-12);
}

TEST(Placement, TheScreenTurnsEachTargetByItsRegion) {
  const JobResult& r = unplaced();
  const RobotSetup setup = robot_setup(demo_job(), r.frame);
  // At the demo's 2.2 m the robot cannot reach round the part from one side: several regions, each
  // turned to face the robot. The screen is optimistic (no joint steps): at most the planner's count.
  const JobResult at = plan_at(demo_cell(2200), "demo cell");
  expect_full_reach(at);
  const PlacementScreen s = screen_placement(r.plan.path.targets, setup, demo_cell(2200));
  EXPECT_GE(s.regions, 2);
  EXPECT_LE(s.regions, static_cast<int>(at.robot->ranges.size()));
  EXPECT_EQ(s.reachable_fraction, 1.0);
  EXPECT_GE(s.min_j5_deg, setup.reach.min_j5_deg);
  // With one region (no turn) the far side is out of reach: at 2.2 m the far rim is 2.65 m away.
  RobotSetup one = setup;
  one.regions = 1;
  const PlacementScreen s1 = screen_placement(r.plan.path.targets, one, demo_cell(2200));
  EXPECT_EQ(s1.regions, 0);
  EXPECT_LT(s1.reachable_fraction, 0.9);
  // Beyond the reach: the IRB 6700-200/2.60 reaches 2.6 m, the part's nearest point at 4 m is 3.55 m away.
  const PlacementScreen far = screen_placement(r.plan.path.targets, setup, demo_cell(4000));
  EXPECT_EQ(far.regions, 0);
  EXPECT_EQ(far.reachable_fraction, 0.0);
}

TEST(Placement, AtOnePointSevenMetresPlanSaysWhichMoveReachesEveryTarget) {
  const JobResult r = plan_at(demo_cell(1700), "1.7 m");
  ASSERT_TRUE(r.robot.has_value());
  EXPECT_LT(r.robot->reachable_fraction, 0.95);  // (the issue: 24 % unreachable on the demo scan)
  ASSERT_TRUE(r.placement_advice.has_value());
  const PlacementAdvice& a = *r.placement_advice;
  EXPECT_NE(a.closer_mm, 0.0);  // too close: the advice moves it away
  EXPECT_LT(a.closer_mm, 0.0);
  EXPECT_NEAR(a.distance_mm, 1700 - a.closer_mm, 1.0);
  EXPECT_NEAR(a.height_mm, 25.4 + a.up_mm, 1.0);
  bool noted = false;
  for (const std::string& n : r.plan.notes) noted = noted || n == a.text;
  EXPECT_TRUE(noted) << a.text;
  EXPECT_NE(a.text.find("cleanpath place"), std::string::npos);
  // The oracle: the advised placement, planned, reaches every target with no laser-on jump.
  const JobResult moved = plan_at(a.part_to_robot, "advised");
  expect_full_reach(moved);
  // A cell that reaches everything gets no advice.
  EXPECT_FALSE(moved.placement_advice.has_value());
}

TEST(Placement, TheSearchedPlacementReachesEveryTargetWhenPlanned) {
  const JobResult& r = unplaced();
  ASSERT_FALSE(r.robot.has_value());
  PlacementInputs in;
  in.plan = &r.plan;
  in.part = &r.part;
  in.index = r.index.get();
  in.slices = &r.slices;
  in.plan_params = effective_plan_params(demo_job());
  in.plan_params.model = r.model.get();
  PlacementParams p;
  p.distance_min_mm = 1600, p.distance_max_mm = 2800, p.distance_step_mm = 200;
  p.height_min_mm = -400, p.height_max_mm = 400, p.height_step_mm = 200;
  p.refine_rounds = 1;
  p.path_screen_top = 8;
  p.verify_top = 2;
  const PlacementResult res = search_placement(in, robot_setup(demo_job(), r.frame), p);
  ASSERT_FALSE(res.candidates.empty());
  const PlacementCandidate& best = res.candidates.front();
  ASSERT_TRUE(best.verified());
  ASSERT_TRUE(best.full_reach());
  EXPECT_GE(best.regions, 2);
  // The search found no more regions than the demo's hand-placed cell needs.
  const JobResult demo = plan_at(demo_cell(2200), "demo cell");
  EXPECT_LE(best.regions, static_cast<int>(demo.robot->ranges.size()));
  // Ranked: no candidate after it is full reach with fewer regions at the same level.
  for (const PlacementCandidate& c : res.candidates) {
    if (c.level == best.level && c.full_reach() && c.min_limit_margin_deg >= p.min_margin_deg) {
      EXPECT_GE(c.regions, best.regions);
    }
  }

  // Written and read back: the same matrix.
  test::TempDir dir;
  const std::filesystem::path f = dir / "placement.yaml";
  {
    std::ofstream(f) << placement_to_yaml(best, p, "IRB6700-200/2.60");
  }
  const Eigen::Isometry3d back = read_placement_file(f);
  EXPECT_LT((back.matrix() - best.part_to_robot.matrix()).cwiseAbs().maxCoeff(), 1e-9);

  // The oracle: the whole job planned with it (regions, touch-up, gate).
  const JobResult planned = plan_at(back, f.string());
  expect_full_reach(planned);
  EXPECT_EQ(static_cast<int>(planned.robot->ranges.size()), best.regions);
  EXPECT_EQ(planned.nominal_placement, f.string());
  bool marked = false;
  for (const std::string& n : planned.plan.notes) marked = marked || n == "NOT CALIBRATED: nominal placement from " + f.string();
  EXPECT_TRUE(marked);
}

TEST(Placement, TheSearchGivesTheSameResultWhateverTheThreadCount) {
  const JobResult& r = unplaced();
  PlacementInputs in;
  in.plan = &r.plan;
  in.part = &r.part;
  in.index = r.index.get();
  in.slices = &r.slices;
  in.plan_params = effective_plan_params(demo_job());
  in.plan_params.model = r.model.get();
  PlacementParams p;
  p.distance_min_mm = 2000, p.distance_max_mm = 2400, p.distance_step_mm = 200;
  p.height_min_mm = 0, p.height_max_mm = 200, p.height_step_mm = 200;
  p.refine_rounds = 1, p.refine_seeds = 1, p.path_screen_top = 3, p.verify_top = 1;
  const RobotSetup setup = robot_setup(demo_job(), r.frame);
  const auto run = [&](int threads) {
    set_thread_count(threads);
    PlacementResult res = search_placement(in, setup, p);
    set_thread_count(0);
    std::string s;
    for (const PlacementCandidate& c : res.candidates) s += placement_to_yaml(c, p, setup.model);
    return std::make_pair(res.screened, s);
  };
  const auto one = run(1), four = run(4);
  EXPECT_EQ(one.first, four.first);
  EXPECT_EQ(one.second, four.second);
  EXPECT_GT(one.second.size(), 0u);
}

TEST(Placement, BadPlacementFilesAreOneErrorNamingTheFile) {
  test::TempDir dir;
  const auto expect_error = [&](const std::string& name, const std::string& text, const std::string& what) {
    const std::filesystem::path f = dir / name;
    if (!text.empty()) std::ofstream(f) << text;
    try {
      (void)read_placement_file(f);
      ADD_FAILURE() << name << " was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.file(), f.string()) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error("missing.yaml", "", "not found");
  expect_error("no_matrix.yaml", "distance_mm: 1900\n", "no 'part_to_robot'");
  expect_error("three_rows.yaml", "part_to_robot:\n  - [1, 0, 0, 0]\n  - [0, 1, 0, 0]\n  - [0, 0, 1, 0]\n", "4 rows");
  expect_error("word.yaml", "part_to_robot:\n  - [1, 0, 0, x]\n  - [0, 1, 0, 0]\n  - [0, 0, 1, 0]\n  - [0, 0, 0, 1]\n",
               "'x' is not a number");
  expect_error("scaled.yaml", "part_to_robot:\n  - [2, 0, 0, 0]\n  - [0, 1, 0, 0]\n  - [0, 0, 1, 0]\n  - [0, 0, 0, 1]\n",
               "orthonormal");
  expect_error("far.yaml", "part_to_robot:\n  - [1, 0, 0, 1e9]\n  - [0, 1, 0, 0]\n  - [0, 0, 1, 0]\n  - [0, 0, 0, 1]\n",
               "within +-100000 mm");
  // Both a calibration and a placement: one error naming both keys.
  JobConfig job;
  job.robot.scan_to_robot = Eigen::Isometry3d::Identity();
  job.robot.calibration_source = "calib.yaml";
  job.robot.placement = demo_cell(2200);
  job.robot.placement_source = "placement.yaml";
  try {
    check_robot_frame(job);
    ADD_FAILURE() << "both keys were accepted";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("robot.calibration (calib.yaml)"), std::string::npos) << w;
    EXPECT_NE(w.find("robot.placement (placement.yaml)"), std::string::npos) << w;
  }
}

TEST(Placement, BadSearchParametersAreRefused) {
  const JobResult& r = unplaced();
  PlacementInputs in;
  in.plan = &r.plan;
  in.part = &r.part;
  in.index = r.index.get();
  in.slices = &r.slices;
  in.plan_params = effective_plan_params(demo_job());
  const RobotSetup setup = robot_setup(demo_job(), r.frame);
  PlacementParams p;
  p.distance_step_mm = 0;
  EXPECT_THROW(search_placement(in, setup, p), Error);
  p = PlacementParams{};
  p.height_min_mm = 500, p.height_max_mm = -500;
  EXPECT_THROW(search_placement(in, setup, p), Error);
  p = PlacementParams{};
  p.distance_step_mm = 1, p.height_step_mm = 1;  // millions of placements
  EXPECT_THROW(search_placement(in, setup, p), Error);
}

}  // namespace
}  // namespace cleanpath
