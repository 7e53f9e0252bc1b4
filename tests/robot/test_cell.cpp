// The cell (issue 18): a program's joints, run through the robot's forward kinematics with the
// table angle, put the TCP on every target, for a part turned by hand, an indexed turntable and a
// coordinated one; the programs drive the table and go home; a coordinated table keeps the ring in
// front of the robot; the cell cycle ranks coordinated < indexed < manual.
#include <gtest/gtest.h>
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <regex>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/post/check.hpp"
#include "cleanpath/post/rapid.hpp"
#include "cleanpath/robot/calibration.hpp"
#include "cleanpath/robot/regions.hpp"

namespace cleanpath {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

enum class Mode { manual, indexed, coordinated };

struct Cell {
  JobConfig job;
  JobResult r;
  Program p;
  SynthTruth truth;
};

/// The sample cell of the demo: the part 2.2 m in front of an IRB 6700-200/2.60, base down.
const Cell& cell(Mode mode, double escape_mm = 300) {
  static std::map<std::pair<Mode, double>, Cell> cache;
  auto it = cache.find({mode, escape_mm});
  if (it != cache.end()) return it->second;
  SynthParams sp;
  sp.points = 150000;
  sp.seed = 1;
  const SynthResult scan = synth_radome(sp);
  Cell c;
  c.job.tool.mount_tilt_deg = 30;
  const Eigen::Isometry3d part_to_robot = parse_matrix4(
      {-0.999999, 0.00101104, 0.000331104, 2200, -0.00101122, -1, 0.000034034, -0.0950298, 0.000331193, 0.000033379, 1,
       25.4204, 0, 0, 0, 1},
      "the sample cell");
  c.job.robot.scan_to_robot = part_to_robot * scan.truth.pose.inverse();
  c.job.robot.turntable = mode != Mode::manual;
  c.job.turntable.coordinated = mode == Mode::coordinated;
  c.job.robot.escape_mm = escape_mm;
  c.truth = scan.truth;
  c.r = run_pipeline(scan.cloud, c.job, "synth");
  EXPECT_TRUE(c.r.robot.has_value());
  if (c.r.robot)
    c.p = build_program(*c.r.robot, c.r.robot_setup, tool_data(c.job), c.job.plan.travel_speed_mm_s, {"test"});
  return cache.emplace(std::make_pair(mode, escape_mm), std::move(c)).first->second;
}

/// The joint moves the RAPID program makes outside the path, read from the Program as main runs
/// it (an independent reading of build_program's flags): MoveAbsJ home at the start, before a
/// routine with home_before and at the end; else a MoveJ from one routine's last target to the
/// next one's first. Each with the table (or part) angle at both ends.
struct Move {
  std::array<double, 6> from, to;
  double from_deg, to_deg;
  std::string what;
};
std::vector<Move> program_joint_moves(const Program& p) {
  std::vector<Move> out;
  const bool table = p.turntable.present;
  const auto angle = [&](const Routine& rt, const ProgramTarget& t) { return table ? t.table_deg : rt.turn_deg; };
  for (std::size_t k = 0; k < p.routines.size(); ++k) {
    const Routine& rt = p.routines[k];
    const ProgramTarget& first = rt.targets.front();
    const std::string name = fmt::format("home/{} -> {}", k, rt.name);
    if (k == 0) {
      out.push_back({p.home_deg, first.joints_deg, table ? 0.0 : angle(rt, first), angle(rt, first), name});
      continue;
    }
    const Routine& prev = p.routines[k - 1];
    const ProgramTarget& last = prev.targets.back();
    if (rt.home_before) {
      // The table turns during the move home; an operator turns the part with the arm at home.
      out.push_back({last.joints_deg, p.home_deg, angle(prev, last), table ? angle(rt, first) : angle(prev, last),
                     prev.name + " -> home"});
      out.push_back({p.home_deg, first.joints_deg, angle(rt, first), angle(rt, first), "home -> " + rt.name});
    } else {
      out.push_back({last.joints_deg, first.joints_deg, angle(prev, last), angle(rt, first), prev.name + " -> " + rt.name});
    }
  }
  const Routine& end = p.routines.back();
  out.push_back({end.targets.back().joints_deg, p.home_deg, angle(end, end.targets.back()), angle(end, end.targets.back()),
                 end.name + " -> home"});
  return out;
}

/// The least distance (mm, negative inside) of the laser head's axis from the TRUE surface along
/// a joint move, sampled every 0.5 deg of the largest joint travel.
double true_clearance_of(const Cell& c, const Move& mv) {
  const RobotModel& model = robot_model(c.r.robot_setup.model);
  const Eigen::Isometry3d part_to_shape = c.truth.pose.inverse() * c.r.frame.scan_to_part.inverse();
  double travel = std::abs(mv.to_deg - mv.from_deg);
  for (int j = 0; j < 6; ++j) travel = std::max(travel, std::abs(mv.to[j] - mv.from[j]));
  const int n = std::max(1, static_cast<int>(std::ceil(travel / 0.5)));
  double worst = 1e300;
  for (int s = 0; s <= n; ++s) {
    const double u = double(s) / n;
    std::array<double, 6> q{};
    for (int j = 0; j < 6; ++j) q[j] = mv.from[j] + u * (mv.to[j] - mv.from[j]);
    const double a = (mv.from_deg + u * (mv.to_deg - mv.from_deg)) * kDeg;
    const Eigen::Isometry3d& b = c.p.turntable.present ? c.p.turntable.base_to_table : c.p.base_to_wobj;
    const Eigen::Isometry3d part_in_base = b * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) * b.inverse() * c.p.base_to_wobj;
    const Eigen::Isometry3d tcp = part_in_base.inverse() * forward(model, joints_from_deg(q)) * c.r.robot_setup.flange_to_tcp;
    const Eigen::Vector3d z = tcp.linear().col(2);
    const Eigen::Vector3d q0 = tcp.translation() - c.job.plan.focal_mm * z;  // the tool point
    for (double d = 0; d <= c.job.tool.head_length_mm; d += 10) {
      const Eigen::Vector3d x = part_to_shape * (q0 - d * z);
      const double r = c.truth.shape.radius_at(x.z());
      const bool inside = x.z() >= 0 && x.z() <= c.truth.shape.length_mm && std::hypot(x.x(), x.y()) < r;
      const double dist = c.truth.shape.distance_to_surface(x) * (inside ? -1 : 1) - c.job.tool.head_radius_mm;
      worst = std::min(worst, dist);
    }
  }
  return worst;
}

Eigen::Isometry3d pose(const ProgramTarget& t) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = t.orientation.toRotationMatrix();
  p.translation() = t.position;
  return p;
}

/// Where the controller puts the TCP for a target: the work object in the base, turned by the table.
Eigen::Isometry3d commanded_in_base(const Program& p, const ProgramTarget& t) {
  if (!p.turntable.present) return p.base_to_wobj * pose(t);
  const Eigen::Isometry3d& b = p.turntable.base_to_table;
  return b * Eigen::AngleAxisd(t.table_deg * kDeg, Eigen::Vector3d::UnitZ()) * b.inverse() * p.base_to_wobj * pose(t);
}

class CellModes : public ::testing::TestWithParam<Mode> {};

TEST_P(CellModes, ForwardKinematicsOfTheJointsPutsTheTcpOnEveryTarget) {
  const Cell& c = cell(GetParam());
  ASSERT_TRUE(c.r.robot.has_value());
  ASSERT_EQ(c.r.robot->reachable_fraction, 1.0);
  const RobotModel& model = robot_model(c.r.robot_setup.model);
  const Eigen::Isometry3d& tcp = c.r.robot_setup.flange_to_tcp;
  std::size_t n = 0;
  double worst_mm = 0, worst_deg = 0;
  for (const Routine& rt : c.p.routines)
    for (const ProgramTarget& t : rt.targets) {
      const Joints q = joints_from_deg(t.joints_deg);
      ASSERT_TRUE(within_limits(model, q));
      const Eigen::Isometry3d fk = forward(model, q) * tcp;
      const Eigen::Isometry3d want = commanded_in_base(c.p, t);
      worst_mm = std::max(worst_mm, (fk.translation() - want.translation()).norm());
      worst_deg = std::max(worst_deg, Eigen::AngleAxisd(fk.linear().transpose() * want.linear()).angle() / kDeg);
      ++n;
    }
  EXPECT_EQ(n, c.r.plan.path.targets.size());
  // IK is exact to rounding; 0.01 mm and 0.001 deg are 1 % of the standoff and incidence tolerances.
  EXPECT_LT(worst_mm, 0.01);
  EXPECT_LT(worst_deg, 1e-3);
  // And the same poses as the planned targets in the part frame (the TCP on the surface plan).
  const auto& ts = c.r.plan.path.targets;
  std::size_t i = 0;
  for (const Routine& rt : c.p.routines)
    for (const ProgramTarget& t : rt.targets) {
      const Eigen::Vector3d planned = c.r.robot->tcp_in_base(i).translation();
      EXPECT_LT((commanded_in_base(c.p, t).translation() - planned).norm(), 1e-6) << i;
      EXPECT_EQ(t.laser, ts[i].laser);
      ++i;
    }
}

TEST_P(CellModes, TheProgramGoesHomeDrivesTheTableAndPassesItsCheck) {
  const Cell& c = cell(GetParam());
  ASSERT_TRUE(c.r.robot.has_value());
  const std::vector<PostFile> files = write_rapid(c.p);
  const auto problems = check_program(files);
  EXPECT_TRUE(problems.empty()) << format_problem(problems.front());
  const std::string& m = files[0].content;
  const std::size_t main = m.find("PROC main()");
  ASSERT_NE(main, std::string::npos);
  EXPECT_NE(m.find("    MoveAbsJ jHome", main), std::string::npos);
  EXPECT_NE(m.rfind("    MoveAbsJ jHome"), m.find("    MoveAbsJ jHome"));  // start and end
  const bool table = GetParam() != Mode::manual;
  EXPECT_EQ(m.find("ActUnit STN1;") != std::string::npos, table);
  EXPECT_EQ(m.find("Turn the part to") != std::string::npos, !table && c.p.routines.size() > 1);
  // Every robtarget carries its table angle (eax_a) with a turntable, 9E9 without.
  static const std::regex rt(R"(CONST robtarget p(\d+)_(\d+) := \[.*\],\[([^,\]]+),)");
  std::size_t seen = 0;
  for (const PostFile& f : files) {
    std::size_t at = 0;
    while ((at = f.content.find("CONST robtarget", at)) != std::string::npos) {
      const std::string line = f.content.substr(at, f.content.find('\n', at) - at);
      std::smatch mt;
      ASSERT_TRUE(std::regex_search(line, mt, rt)) << line;
      const ProgramTarget& t = c.p.routines[std::stoul(mt[1]) - 1].targets[std::stoul(mt[2]) - 1];
      if (table) EXPECT_NEAR(std::stod(mt[3]), t.table_deg, 1e-4) << line;
      else EXPECT_EQ(mt[3].str(), "9E9");
      ++seen, ++at;
    }
  }
  EXPECT_EQ(seen, c.r.plan.path.targets.size());
  // The laser-off hook rides along.
  ASSERT_EQ(files[files.size() - 1].name, "cleanpath_SYS.cfg");
  EXPECT_NE(files[files.size() - 1].content.find("-Routine \"cleanpath_laser_off\" -Shelf \"STOP\""), std::string::npos);
  EXPECT_NE(files[files.size() - 2].content.find("SetDO doLaserOn, 0;"), std::string::npos);
}

TEST_P(CellModes, EveryJointMoveOfTheProgramClearsTheTruePart) {
  const Cell& c = cell(GetParam());
  ASSERT_TRUE(c.r.robot.has_value());
  EXPECT_TRUE(c.r.safety.plan_failures.empty()) << c.r.safety.summary();
  const auto moves = program_joint_moves(c.p);
  EXPECT_GE(moves.size(), c.p.routines.size() + 1);
  for (const Move& mv : moves) {
    // The checker models the head on the fitted surface (sub-mm from the truth) and samples every
    // 1 deg: 2 mm under the clearance covers both.
    EXPECT_GT(true_clearance_of(c, mv), c.job.safety.clearance_mm - 2) << mv.what;
  }
}

INSTANTIATE_TEST_SUITE_P(Cell, CellModes, ::testing::Values(Mode::manual, Mode::indexed, Mode::coordinated),
                         [](const auto& info) {
                           return std::string(info.param == Mode::manual    ? "Manual"
                                              : info.param == Mode::indexed ? "Indexed"
                                                                            : "Coordinated");
                         });

TEST(CellTurntable, IndexedHoldsOneAngleARoutineAndCoordinatedKeepsTheRingInFrontOfTheRobot) {
  const Cell& ix = cell(Mode::indexed);
  ASSERT_GT(ix.p.routines.size(), 1u);
  for (const Routine& rt : ix.p.routines) {
    for (const ProgramTarget& t : rt.targets) EXPECT_EQ(t.table_deg, rt.turn_deg);
    EXPECT_GE(rt.turn_deg, -360.0);
    EXPECT_LE(rt.turn_deg, 360.0);
  }
  const Cell& co = cell(Mode::coordinated);
  ASSERT_EQ(co.p.routines.size(), 1u);  // whole rings, one pass
  // Where the laser works, seen from the table axis in the robot base: away from the apex (radius
  // > 100 mm, where the table's speed cap never binds) the ring's working point stays put while
  // the part turns under it. Without the table it would sweep the full 360 deg.
  const Eigen::Isometry3d& b = co.p.turntable.base_to_table;
  double lo = 1e9, hi = -1e9;
  double table_lo = 1e9, table_hi = -1e9;
  for (const ProgramTarget& t : co.p.routines[0].targets) {
    table_lo = std::min(table_lo, t.table_deg), table_hi = std::max(table_hi, t.table_deg);
    if (!t.laser || std::hypot(t.position.x(), t.position.y()) < 100) continue;
    const Eigen::Vector3d in_table = b.inverse() * commanded_in_base(co.p, t).translation();
    double a = std::atan2(in_table.y(), in_table.x()) / kDeg;
    if (lo < 1e8 && a - lo > 180) a -= 360;
    if (lo < 1e8 && hi - a > 180) a += 360;
    lo = std::min(lo, a), hi = std::max(hi, a);
  }
  EXPECT_LT(hi - lo, 10.0) << lo << " .. " << hi;
  EXPECT_GT(table_hi - table_lo, 350.0);  // the table does the turning
  EXPECT_GE(table_lo, -360.0);
  EXPECT_LE(table_hi, 360.0);
  // The cell cycle: one pass beats indexing, which beats an operator's turns (120 s each).
  const Cell& mn = cell(Mode::manual);
  EXPECT_LT(co.r.plan.metrics.cell_cycle_time_s, ix.r.plan.metrics.cell_cycle_time_s);
  EXPECT_LT(ix.r.plan.metrics.cell_cycle_time_s, mn.r.plan.metrics.cell_cycle_time_s);
  EXPECT_GE(mn.r.plan.metrics.region_change_s, 120.0 * static_cast<double>(mn.p.routines.size() - 1));
  // Home and back each time the operator turns the part: joint moves of seconds, not nothing.
  EXPECT_GT(mn.r.plan.metrics.home_move_s, 2.0 * static_cast<double>(mn.p.routines.size()));
}

TEST(CellTurntable, WithoutEscapesAJointMoveThroughThePartIsRefusedAndIsRealOnTheTrueSurface) {
  // From a retract 50 mm off the part, MoveAbsJ home swings the head through it (the demo cell,
  // an operator turning the part): the gate names the move, and the true surface agrees.
  const Cell& c = cell(Mode::manual, 0);
  ASSERT_TRUE(c.r.robot.has_value());
  std::size_t refused = 0;
  for (const std::string& f : c.r.safety.plan_failures) refused += f.rfind("joint move ", 0) == 0;
  EXPECT_GT(refused, 0u) << c.r.safety.summary();
  EXPECT_FALSE(c.r.safety.ok());
  double worst = 1e300;
  for (const Move& mv : program_joint_moves(c.p)) worst = std::min(worst, true_clearance_of(c, mv));
  EXPECT_LT(worst, 0.0);  // inside the true part
}

TEST(CellTurntable, LimitsTooNarrowForTheCoordinatedPathAreAnError) {
  SynthParams sp;
  sp.points = 60000;
  sp.seed = 2;
  const SynthResult scan = synth_radome(sp);
  JobConfig job;
  job.tool.mount_tilt_deg = 30;
  job.robot.scan_to_robot = parse_matrix4({-1, 0, 0, 2200, 0, -1, 0, 0, 0, 0, 1, 25, 0, 0, 0, 1}, "cell") *
                            scan.truth.pose.inverse();
  job.robot.turntable = true;
  job.turntable.coordinated = true;
  job.plan.pattern = Pattern::one_way;  // every ring turns the same way: the angle grows a turn a ring
  try {
    run_pipeline(scan.cloud, job, "synth");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("turntable.limits_deg"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cleanpath

namespace cleanpath {
namespace {

TEST(CellTool, AMeasured6DofTcpIsWhatTheProgramsCarryAndWhatTheJointsReach) {
  // A head mounted 30 deg about the flange y, 4 deg about x, the focal point 12 mm off centre: a
  // measured TCP, not the tilt shortcut.
  const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitY()) *
                                                  Eigen::AngleAxisd(4 * kDeg, Eigen::Vector3d::UnitX()));
  JobConfig job = parse_job(fmt::format("tool:\n  tcp: [262.5, 12, 480.25, {}, {}, {}, {}]\n", q.w(), q.x(), q.y(), q.z()),
                            "test");
  ASSERT_TRUE(job.tool.tcp.has_value());
  const ToolData t = tool_data(job);
  EXPECT_LT((t.tcp_mm - Eigen::Vector3d(262.5, 12, 480.25)).norm(), 1e-12);
  EXPECT_LT(t.tcp_orientation.angularDistance(q), 1e-9);
  // The shortcut is overridden.
  job.tool.mount_tilt_deg = 10;
  EXPECT_LT(tool_data(job).tcp_orientation.angularDistance(q), 1e-9);
  // And the robot reaches the targets with it: FK of the joints through this TCP.
  SynthParams sp;
  sp.points = 60000;
  sp.seed = 3;
  const SynthResult scan = synth_radome(sp);
  job.robot.scan_to_robot = parse_matrix4({-1, 0, 0, 2200, 0, -1, 0, 0, 0, 0, 1, 25, 0, 0, 0, 1}, "cell") *
                            scan.truth.pose.inverse();
  const JobResult r = run_pipeline(scan.cloud, job, "synth");
  ASSERT_TRUE(r.robot.has_value());
  const Program p = build_program(*r.robot, r.robot_setup, tool_data(job), job.plan.travel_speed_mm_s, {});
  EXPECT_LT(p.tool.tcp_orientation.angularDistance(q), 1e-9);
  const RobotModel& model = robot_model(r.robot_setup.model);
  Eigen::Isometry3d tcp = Eigen::Isometry3d::Identity();
  tcp.linear() = q.toRotationMatrix();
  tcp.translation() = Eigen::Vector3d(262.5, 12, 480.25);
  std::size_t checked = 0;
  for (std::size_t k = 0; k < p.routines.size(); ++k)
    for (std::size_t i = 0; i < p.routines[k].targets.size(); ++i) {
      const ProgramTarget& pt = p.routines[k].targets[i];
      if (!r.robot->reach[checked].reachable) {
        ++checked;
        continue;
      }
      const Eigen::Isometry3d fk = forward(model, joints_from_deg(pt.joints_deg)) * tcp;
      EXPECT_LT((fk.translation() - (p.base_to_wobj * pt.position)).norm(), 0.01);
      ++checked;
    }
  EXPECT_EQ(checked, r.plan.path.targets.size());
  // The RAPID tooldata prints it.
  const std::string m = write_rapid(p)[0].content;
  EXPECT_NE(m.find("PERS tooldata tLaser := [TRUE,[[262.500,12.000,480.250],"), std::string::npos);
}

}  // namespace
}  // namespace cleanpath
