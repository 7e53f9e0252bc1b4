// A light companion of test_cell.cpp (which plans four 150 k point cells: minutes under ASan): the
// turntable's code paths on a small scan, so the sanitizer suite runs them too. An indexed and a
// coordinated cell: the programs' joints reach every target through FK with the table angle, and
// every dialect written passes check-program.
#include <gtest/gtest.h>

#include <numbers>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/job/verdict.hpp"
#include "cleanpath/post/check.hpp"
#include "cleanpath/robot/calibration.hpp"
#include "cleanpath/robot/regions.hpp"

namespace cleanpath {
namespace {

class SmallTurntable : public ::testing::TestWithParam<bool> {};

TEST_P(SmallTurntable, JointsReachEveryTargetAndEveryProgramPassesItsCheck) {
  SynthParams sp;
  sp.points = 30000;
  sp.seed = 5;
  const SynthResult scan = synth_radome(sp);
  JobConfig job;
  job.tool.mount_tilt_deg = 30;
  job.robot.scan_to_robot = parse_matrix4({-1, 0, 0, 2200, 0, -1, 0, 0, 0, 0, 1, 25, 0, 0, 0, 1}, "cell") *
                            scan.truth.pose.inverse();
  job.robot.turntable = true;
  job.turntable.coordinated = GetParam();
  const JobResult r = run_pipeline(scan.cloud, job, "synth");
  ASSERT_TRUE(r.robot.has_value());
  const Program p = build_program(*r.robot, r.robot_setup, tool_data(job), job.plan.travel_speed_mm_s, {"test"});
  ASSERT_TRUE(p.turntable.present);
  const RobotModel& model = robot_model(r.robot_setup.model);
  const Eigen::Isometry3d& b = p.turntable.base_to_table;
  std::size_t i = 0;
  for (const Routine& rt : p.routines)
    for (const ProgramTarget& t : rt.targets) {
      if (r.robot->reach[i++].reachable) {
        Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
        pose.linear() = t.orientation.toRotationMatrix();
        pose.translation() = t.position;
        const Eigen::Isometry3d want = b * Eigen::AngleAxisd(t.table_deg * std::numbers::pi / 180, Eigen::Vector3d::UnitZ()) *
                                       b.inverse() * p.base_to_wobj * pose;
        const Eigen::Isometry3d fk = forward(model, joints_from_deg(t.joints_deg)) * r.robot_setup.flange_to_tcp;
        EXPECT_LT((fk.translation() - want.translation()).norm(), 0.01);
      }
    }
  EXPECT_EQ(i, r.plan.path.targets.size());
  EXPECT_EQ(p.routines.size() == 1, GetParam());
  const std::vector<std::string> written = programs_written(r, job, true);
  EXPECT_EQ(written.size(), GetParam() ? 2u : 4u);  // coordinated: RAPID and CSV only
  for (const std::string& d : written) {
    const auto problems = check_program(post_program(p, d));
    EXPECT_TRUE(problems.empty()) << d << ": " << format_problem(problems.front());
  }
}

INSTANTIATE_TEST_SUITE_P(Turntable, SmallTurntable, ::testing::Values(false, true),
                         [](const auto& info) { return std::string(info.param ? "Coordinated" : "Indexed"); });

}  // namespace
}  // namespace cleanpath
