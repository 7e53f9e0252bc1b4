#pragma once
// Regions (the paper's vertical segmentation, Fig. 12a) and the robot program built from a plan.
//
// A robot standing beside a radome cannot reach all the way round it. The circumference is split into
// n equal angular regions; region k is cleaned after the part is turned about its axis by
// turn_k = -k 360/n deg, which brings it to face the robot (region 0 is centred on the azimuth of the
// robot base as seen from the part axis, so it needs no turn). n is the smallest count (1..max) for
// which every target of every region has an inverse-kinematics solution inside the joint limits with
// no joint jump; n = 1 is a full closed ring per layer, n > 1 open arcs per region (plan/plan.hpp).
// When no count up to max works the best one is kept: most targets reachable, then fewest joint
// jumps on laser-on moves (issue 14), then fewest jumps; the unreachable targets and the jumps are
// reported, and the safety gate refuses the program when a target is unreachable or a laser-on move
// steps a joint past the limit. Each region's reachability is solved with the targets' laser flags,
// so a jump that cannot be avoided goes on a laser-off move when one can take it
// (robot/reachability.hpp): a reorientation with the laser off, reported, not refused.
//
// Roll: the robot may turn the tool about its axis only by 180 deg by default (robot.roll_step_deg):
// the galvo line, and the h x w field of step mode, are symmetric under a half turn but not under any
// other rotation. A head with a round spot and no scanner may allow any roll (e.g. 5 deg steps).
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <limits>
#include <vector>

#include "cleanpath/plan/plan.hpp"
#include "cleanpath/plan/surface_model.hpp"
#include "cleanpath/post/program.hpp"
#include "cleanpath/robot/kinematics.hpp"
#include "cleanpath/robot/reachability.hpp"

namespace cleanpath {

/// A single-axis turntable under the part (robot.turntable, turntable.*). The part stands on it on
/// its symmetry axis; the program drives it as an external axis (post/program.hpp Turntable).
///  - indexed: the table turns to region k's angle between regions (laser off), as the operator
///    would; one angle per region.
///  - coordinated: one region; the table turns during each ring so the target in front of the robot
///    keeps facing it and the arm holds nearly one pose (a whole ring in one pass). The angle follows
///    the target's azimuth, its rate capped at speed_deg_s over each move's time (near the apex the
///    arm takes the rest of the turn), inside [min_deg, max_deg].
struct TurntableSetup {
  bool enabled = false;
  bool coordinated = false;
  std::string unit = "STN1";
  /// The table frame in the robot base (z: the rotation axis, origin on it); none: the part frame
  /// (the fitted part axis through the calibration), i.e. the part is centred on the table.
  std::optional<Eigen::Isometry3d> base_to_table;
  double min_deg = -360, max_deg = 360;  ///< the table's angle limits
  double speed_deg_s = 60;               ///< its speed (region changes; the coordinated rate cap)
};

struct RobotSetup {
  std::string model = "IRB6700-200/2.60";
  Eigen::Isometry3d part_to_robot = Eigen::Isometry3d::Identity();  ///< part frame -> robot base
  Eigen::Isometry3d flange_to_tcp = Eigen::Isometry3d::Identity();   ///< the TCP (focal point) in tool0
  ReachParams reach;
  int regions = 0;       ///< robot.regions: 0 = the smallest count that works, else exactly this
  int max_regions = 16;  ///< robot.max_regions
  TurntableSetup turntable;
  std::array<double, 6> home_deg{0, -20, 20, 0, 60, 0};  ///< robot.home_deg (checked inside the limits)
  /// The table frame in the robot base: turntable.base_to_table when given and the table is
  /// enabled, else the part frame (the operator turns the part about its own axis).
  Eigen::Isometry3d table_frame() const;
};

struct RegionsResult {
  std::vector<AzimuthRange> ranges;
  std::vector<double> turn_rad;        ///< per region: the part's (the table's) angle, absolute
  /// Coordinated turntable: the table angle at each target of plan.path (radians); empty otherwise
  /// (the region's turn_rad holds for all its targets).
  std::vector<double> table_rad;
  Eigen::Isometry3d base_to_table = Eigen::Isometry3d::Identity();  ///< RobotSetup::table_frame()
  Plan plan;                           ///< planned with these regions
  std::vector<TargetReach> reach;      ///< per target of plan.path
  double reachable_fraction = 0, min_j5_deg = 0, min_limit_margin_deg = 0;
  double max_step_deg = 0;            ///< largest joint step of any move inside a region (jumps included)
  double max_step_laser_on_deg = 0;   ///< the same over laser-on moves
  double max_step_laser_off_deg = 0;  ///< the same over laser-off moves
  int jumps = 0;                      ///< moves above robot.max_joint_step_deg, laser on or off
  int laser_on_jumps = 0;             ///< those on laser-on moves
  std::vector<std::string> notes;
  /// The table angle of target i (radians): table_rad[i], else its region's turn.
  double table_angle(std::size_t i) const;
  /// The motion of the table (or the operator's turn) by `angle` about the table axis, in the base
  /// frame: base_to_table * Rz(angle) * base_to_table^-1.
  Eigen::Isometry3d table_motion(double angle) const;
  /// The robot-base TCP pose of target i (its table angle applied).
  Eigen::Isometry3d tcp_in_base(std::size_t i) const;
  Eigen::Isometry3d part_to_robot = Eigen::Isometry3d::Identity();
};

/// The orientation the robot is commanded to at a target of pose `tcp` (base or work object frame):
/// its rotation with the roll about the tool axis the reachability solver chose (when reachable),
/// unit, w >= 0.
Eigen::Quaterniond commanded_orientation(const Eigen::Isometry3d& tcp, const TargetReach& reach);

/// The moves of the cell outside the cleaning path, as build_program orders them: from home to the
/// first approach, between regions, from the last retract back home. Joint moves take
/// joint_move_time_s; a turntable turns at turntable.speed_deg_s while the arm moves (the slower of
/// the two); an operator's turn takes `manual_turn_s` with the arm at home.
struct CellMoves {
  double home_s = 0;           ///< joint moves from and to home (start, end, where needed), the table turning meanwhile
  double region_change_s = 0;  ///< the rest of the time between regions (joint moves with the table turning, manual turns)
  int home_moves = 0;          ///< MoveAbsJ home in the program: the first (from wherever the arm stands, not timed), then each timed one
};
CellMoves cell_moves(const RegionsResult& r, const RobotSetup& setup, double manual_turn_s);

/// Escape moves (issue 18): the joint moves of the cell (home, region changes) swing the arm in
/// joint space, and from a retract 50 mm off the surface that swing can carry the head through
/// the part. So each region's path is extended: before its first target (the approach) and after
/// its last (the retract) points on the tool axis out to `escape_mm` further, every `step_mm`
/// (laser off, travel speed, the outermost a stop point). The joint moves then run between the
/// outer points and the head goes in and out along its own beam axis. Each escape is the longest of
/// escape_mm, 2/3 and 1/3 of it whose points all have an inverse-kinematics solution inside the
/// limits (none: no escape there). reach is solved again.
/// Lift (issue 26/27): with lift_to_z set, each escape goes on straight up the part's axis (the
/// orientation kept, every step_mm, each point reachable or the lift ends at the last that is) to
/// that height of the part frame (e.g. above the apex): the part narrows upwards, so a head outside
/// it at the escape stays outside on the way up, and the joint move to home or to the next region
/// starts above the part instead of beside its rim.
struct EscapeParams {
  double escape_mm = 300;   ///< robot.escape_mm (0: none)
  double step_mm = 50;      ///< samples along the line (the joint-step check runs between them)
  double speed_mm_s = 250;  ///< plan.travel_speed_mm_s
  double lift_to_z = std::numeric_limits<double>::quiet_NaN();  ///< part-frame height to lift to (NaN: no lift)
};
/// Returns the indices of the inserted targets in the new path, ascending.
std::vector<std::size_t> add_escapes(RegionsResult& r, const RobotSetup& setup, const EscapeParams& params);

/// The laser head's body for the clearance of joint moves: a cylinder of `radius_mm` from the tool
/// point (the TCP moved back `focal_mm` along the beam) back `length_mm` towards the flange.
struct HeadBody {
  double focal_mm = 300, length_mm = 250, radius_mm = 60;
};
/// The joint moves outside the path (home -> first approach, retract -> home, retract -> next
/// approach; the table turning meanwhile), sampled every 1 deg of the largest joint's travel as the
/// controller interpolates them (linear in the joints and the table angle), checked against the
/// part's surface model: each move on which the head's body comes closer than `clearance_mm` to
/// the part (or enters it) gives one line naming the move and the distance. Empty: all clear.
/// Limits: the head only (not the arm's links); the part (not the fixture or the table).
std::vector<std::string> joint_move_clearance(const RegionsResult& r, const RobotSetup& setup, const SurfaceModel& model,
                                              const HeadBody& head, double clearance_mm);

/// Plans regions (see the file comment). `plan_params` as for plan_path.
RegionsResult plan_regions(const std::vector<CleaningPoint>& points, const PointCloud& part_cloud,
                           const NeighbourIndex& index, const Slices& slices, const PlanParams& plan_params,
                           const RobotSetup& setup);

/// Solves the reachability of r.plan again, after its path changed (the touch-up pass), with the
/// same regions; reach, statistics and notes are replaced.
void resolve_reach(RegionsResult& r, const RobotSetup& setup);

/// The controller-neutral program (post/program.hpp): one routine per region, targets = TCP in the
/// work object frame (without a turntable: the part frame at calibration, the region's turn
/// applied; with one: the part frame, the table angle in table_deg), joints and confdata from the
/// reachability result; Routine::turn_deg absolute; home_before at the first routine, before every
/// manual turn and where the arm configuration changes.
Program build_program(const RegionsResult& regions, const RobotSetup& setup, const ToolData& tool,
                      double travel_speed_mm_s, const std::vector<std::string>& header);

}  // namespace cleanpath
