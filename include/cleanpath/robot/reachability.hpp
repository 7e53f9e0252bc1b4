#pragma once
// Reachability of a tool path by an OPW robot (robot/kinematics.hpp), and the joint solution the
// program runs: one arm configuration (ABB cfx) for the whole path, joint-space continuity, a margin
// from the wrist singularity and from the joint limits. The paper (section 3) checked reachability
// by simulation in RobotStudio; this is our replacement, computed from the scan-planned path.
//
// The laser beam is symmetric about its axis, so each TCP target may be turned about its own z by a
// roll r in [-roll_range, roll_range] (sampled every roll_step, 0 always among the samples). For
// every configuration c (the 8 OPW branches) a dynamic programme runs over the targets, its states
// (roll sample, turn of J4 and J6 — their ranges exceed one revolution, so J +- 360 deg may be the
// in-limit value) being the in-limit solutions of branch c with |J5| >= min_j5_deg. A move between
// consecutive targets is allowed when no joint moves more than max_joint_step_deg. The programme
// minimises the total joint travel sum |dq| (rad; plus sum dq^2, which prefers even steps), plus,
// averaged over the targets (so the balance does not depend on the sampling density), a penalty
// soft_margin - margin (rad) for each joint closer than soft_margin_deg to a limit and a tie-break
// 1e-6 * roll^2 (prefer the planned tool orientation). So keeping the whole path 10 degrees clear of
// the limits is worth up to about 10 degrees of extra travel of one joint. Targets without any
// state in c are unreachable (skipped; the move goes from the
// previous reachable target to the next); when no allowed move links two reachable targets the
// programme takes a jump (counted, flagged on the target after it) rather than failing.
//
// Jumps under the laser (issue 14): a jump on a laser-on move turns the tool while it cleans (a
// 360 deg unwinding of J4 or J6 is the robot dwelling on one spot of the composite, burning it),
// one on a laser-off move is a reorientation the controller makes with the laser off (acceptable,
// still reported). With per-target laser flags (the move ENDING at target i is laser-on when
// laser_on[i], plan/path.hpp; a move bridging unreachable targets is laser-on when any of its moves
// is) the programme minimises, in this order: laser-on jumps, all jumps, cost. So one laser-on jump
// is worse than any number of laser-off ones: the programme moves a wrist flip to a laser-off move
// (a layer transition, the approach) whenever one exists that can take it. Without flags every move
// counts as laser-on. The configuration kept is the one reaching most targets, then the least
// (laser-on jumps, jumps, cost).
//
// Limits: joint steps are checked between consecutive targets only (the controller interpolates in
// Cartesian space between them, so a finely sampled path is needed for the check to mean the whole
// motion); no collision checking; no joint speed or acceleration model. Work per configuration is
// O(targets * states * w), states <= 4 * roll samples (72 by default) and w the states whose J6 is
// within one step of a given J6 (typically 2 * max_step / roll_step * 2).
// Deterministic: the same input gives the same output whatever the thread count.

#include <Eigen/Geometry>

#include <string>
#include <vector>

#include "cleanpath/robot/kinematics.hpp"

namespace cleanpath {

struct ReachParams {
  double max_joint_step_deg = 30;  ///< largest joint change between consecutive targets
  double roll_step_deg = 5;        ///< roll sampling (<= 0: no roll freedom)
  double roll_range_deg = 180;     ///< roll in [-range, range] (0: no roll freedom)
  double min_j5_deg = 2;           ///< states with |J5| below this are excluded (wrist singularity)
  double soft_margin_deg = 10;     ///< limit distance below which a state is penalised (0: off)
};

struct TargetReach {
  bool reachable = false;
  Joints joints{};           ///< radians, ABB convention (J4, J6 on the turn chosen)
  double roll_rad = 0;       ///< roll about the TCP z applied to the target
  double j5_deg = 0;         ///< |J5|: distance from the wrist singularity
  double limit_margin_deg = 0;  ///< distance of the nearest joint from its limit
  bool jump_before = false;  ///< the move from the previous reachable target exceeds the step limit
  double step_deg = 0;       ///< largest joint change of that move (0 at the first reachable target)
  int step_joint = -1;       ///< its joint, 0..5 (-1 at the first reachable target)
  bool laser_on = true;      ///< that move is laser-on (as solve_path was told; true without flags)
  Eigen::Isometry3d flange = Eigen::Isometry3d::Identity();  ///< flange pose solved for (mm)
};

struct ReachResult {
  std::vector<TargetReach> targets;  ///< one per input target, same order
  double reachable_fraction = 0;
  double min_j5_deg = 0;            ///< over reachable targets (0 when none)
  double min_limit_margin_deg = 0;  ///< over reachable targets (0 when none)
  double max_step_deg = 0;          ///< largest joint step between consecutive reachable targets, every move (jumps included)
  double max_step_laser_on_deg = 0;   ///< the same over laser-on moves
  double max_step_laser_off_deg = 0;  ///< the same over laser-off moves
  int jumps = 0;                    ///< discontinuities (moves above max_joint_step_deg), laser on or off
  int laser_on_jumps = 0;           ///< those on laser-on moves (the safety gate refuses them)
  int configuration = -1;           ///< ABB cfx of the kept arm configuration (-1: nothing reachable)
  std::string note;                 ///< one line for the report
};

/// tcp_in_base[i]: desired TCP pose in the base frame (mm); flange_to_tcp: the tool (TCP in the
/// flange frame); laser_on: empty (every move laser-on) or one flag per target, true when the move
/// ending at that target is laser-on (Target::laser). See the file comment. Throws Error for bad
/// parameters (non-positive step limit, negative roll range, min_j5 or soft margin, more than 3600
/// roll samples, laser_on of another size than tcp_in_base).
ReachResult solve_path(const RobotModel& robot, const Eigen::Isometry3d& flange_to_tcp,
                       const std::vector<Eigen::Isometry3d>& tcp_in_base, const ReachParams& params,
                       const std::vector<bool>& laser_on = {});

/// The roll samples solve_path uses: 0, +-step, +-2 step, ... within [-range, range] (a full turn
/// counted once), ascending.
std::vector<double> roll_samples(const ReachParams& params);

}  // namespace cleanpath
