#pragma once
// Placement search (issue 18): where to put the part in front of the robot so that the robot reaches
// every target, with the fewest regions (part turns), the best wrist and joint-limit margins and the
// shortest cell cycle; and, for a plan that cannot reach every target, which small change of the
// placement would.
//
// Parametrisation (Placement): the part frame (z = the symmetry axis, origin at the base centre,
// align/frame.hpp) stands with its axis vertical (part z = robot z), its base centre at distance d
// from the robot's axis 1 along the direction at azimuth a about the robot z (a = 0: robot base +x),
// its base plane at height z0 in the robot base frame, and the part turned by psi about its own
// axis:  part_to_robot = Rz(a) T(d, 0, z0) Rz(psi).  The demo's cell is a = 0, d = 2200, z0 = 25,
// psi = 180 deg (its part x axis points back to the robot).
//
// Screening (fast, on a subsample of the targets): the plan's targets in the part frame do not
// depend on the placement except through the region split (robot/regions.hpp): with n regions a
// target at part azimuth phi belongs to the region k whose range [f - w/2 + k w, f + w/2 + k w)
// holds phi (w = 360/n deg, f the azimuth of the robot base seen from the part axis) and is turned
// by -k w. For every target and every OPW arm configuration c (ABB cfx) the screen asks whether some
// roll sample (ReachParams) gives a solution of branch c inside the joint limits (J4, J6 on any turn)
// with |J5| >= min_j5_deg; a region passes when one configuration serves all its targets (the
// reachability DP keeps one configuration per region), a count n when every region passes; the
// placement's region count is the smallest n (1..max_regions) that passes. The margin figures are
// the screen's best per target (for each configuration the solution with the largest
// min(|J5|, limit margin)), their minimum over the region's targets for the best configuration.
// Each screened target is screened a second time lifted by plan.approach_mm along its tool axis (the
// head moved back from the part, as the approach, the retract and the touch-up pass's transits move
// it): a placement at the very edge of the reach, which cleans every ring but fails those laser-off
// moves, does not pass.
//
// The per-target screen is optimistic: it checks no joint step between targets. On the demo cell it
// passes 2 regions at 2.0 m where the region planner needs 9: the arcs of few wide regions cannot be
// followed without a wrist flip (a 160-190 deg J4/J6 jump) on a laser-on move. So the best
// placements of the per-target screen (the best turn psi of each (distance, height), at most
// path_screen_top of them) are path-screened: the reachability programme itself (solve_path, with
// its joint-step and laser-on jump checks) on the unsplit plan's targets split by region, each
// region's targets in path order, a move bridging targets of other regions counted laser-off (the
// region plan makes it a transition), the count chosen as plan_regions chooses it (from the
// per-target count up: the first with every target reachable and no jump, else the best). The steps
// are then halved around the best and the new placements screened both ways; finally at least
// verify_top of the best (on until one keeps min_margin_deg, at most twice as many) are planned for
// real with plan_regions (its own arcs and transitions, the job's robot.regions), which is what
// `cleanpath place` reports. The path screen still misses the region plan's arc ends (a path-screened
// 3 can need 4) and nothing here sees the touch-up pass, so `cleanpath place` plans the whole job with
// the best verified candidates and writes the first that reaches every target.
//
// Ranking (verified candidates first, then path-screened, then per-target-screened): full reach
// (every target reachable, no joint jump on a laser-on move), then a joint-limit margin of at least
// min_margin_deg (a nominal cell is never exact), then fewest regions, then the margin score
// min(min |J5|, min limit margin) in whole degrees capped at 30 deg (beyond that more margin buys
// nothing), then the shortest cell cycle: the plan's robot cycle plus, per region change, the move
// between regions at travel speed and the part's turn (turn_time_s: a manual turn by an operator
// ~120 s; with a turntable, robot.turntable, the turntable's turn, turntable_turn_s, default 15 s).
// Both cycle figures are kept, so the output says what a turntable would save.
//
// Limits: the axis stays vertical (no tilted placement); the azimuth a is searched only over the
// given list (default 0: the IRB 6700's J1 turns +-170 deg, so an azimuth matters only near that
// limit); the grid is coarse (100 mm, 90 deg, refined twice by halves around the best 3) and the
// screens are heuristics, so the result is a good placement, not provably the best one; a
// joint-limit margin under min_margin_deg is written when nothing searched keeps it (the one-sided
// test scan: 1.4 deg); no collision model of the cell (the part's stand, fences), only the robot's
// reach; a placement is judged for the given tool (tool.tcp / tool.mount_tilt_deg change
// everything). Deterministic: every candidate is evaluated independently and the results ranked by
// a total order, so the same input gives the same result whatever the thread count.
#include <Eigen/Geometry>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cleanpath/plan/plan.hpp"
#include "cleanpath/robot/regions.hpp"

namespace cleanpath {

struct Placement {
  double distance_mm = 2200;  ///< d: base centre from the robot's axis 1, horizontally
  double height_mm = 0;       ///< z0: the part's base plane in the robot base frame
  double psi_deg = 0;         ///< the part turned about its own axis
  double azimuth_deg = 0;     ///< a: direction of the part from the robot, about the robot z
};

/// Rz(a) T(d, 0, z0) Rz(psi) (see the file comment).
Eigen::Isometry3d placement_transform(const Placement& p);

struct PlacementParams {
  double distance_min_mm = 1200, distance_max_mm = 3000, distance_step_mm = 100;
  double height_min_mm = -900, height_max_mm = 600, height_step_mm = 100;
  double psi_step_deg = 90;                 ///< psi in [0, 360) in these steps (refined by halves)
  std::vector<double> azimuths_deg = {0};   ///< a values searched
  int refine_rounds = 2;                    ///< rounds of halving the steps around the best candidates
  int refine_seeds = 3;                     ///< candidates refined around each round
  std::size_t sample_targets = 600;         ///< targets screened (evenly spread over the path; 0: all)
  int path_screen_top = 16;                 ///< best per-target-screened placements path-screened
  int verify_top = 3;                       ///< path-screened candidates verified with plan_regions
  double travel_speed_mm_s = 500;           ///< moves between regions (plan.travel_speed_mm_s)
  double turn_time_s = 120;                 ///< a region change without a turntable (robot.turn_time_s)
  double turntable_turn_s = 15;             ///< a region change with a turntable
  bool turntable = false;                   ///< robot.turntable: rank by the turntable's cycle
  /// A full-reach placement whose joints come closer than this to a limit ranks after every one
  /// that keeps it (degrees): a nominal cell is never exact, and the touch-up arcs come later.
  double min_margin_deg = 3;
};

/// What the screen says of one placement (see the file comment).
struct PlacementScreen {
  int regions = 0;                 ///< the smallest count that reaches every screened target; 0: none up to max
  double reachable_fraction = 0;   ///< screened targets reachable with `regions` (with max_regions when 0)
  double min_j5_deg = 0, min_limit_margin_deg = 0;  ///< the screen's best, minimum over the targets
};

/// How far a candidate was judged: by the per-target screen, by the path screen (the reachability
/// programme, solve_path, on the unsplit plan's targets split by region), or by plan_regions itself.
enum class PlacementLevel { target_screen = 0, path_screen = 1, verified = 2 };

struct PlacementCandidate {
  Placement placement;
  Eigen::Isometry3d part_to_robot = Eigen::Isometry3d::Identity();
  PlacementScreen screen;            ///< the per-target screen
  PlacementLevel level = PlacementLevel::target_screen;
  /// The figures of the highest level reached (regions 0: none up to max_regions passes).
  int regions = 0;
  double reachable_fraction = 0;
  double min_j5_deg = 0, min_limit_margin_deg = 0;
  int jumps = 0, laser_on_jumps = 0;
  double robot_cycle_s = 0;          ///< verified: the plan's robot cycle (moves, cleaning)
  double region_moves_s = 0;         ///< verified: the moves between regions at travel speed
  double cycle_manual_s = 0;         ///< verified: robot cycle + moves + turn_time_s per region change
  double cycle_turntable_s = 0;      ///< verified: robot cycle + moves + turntable_turn_s per region change
  bool verified() const { return level == PlacementLevel::verified; }
  bool full_reach() const { return regions > 0 && reachable_fraction >= 1.0 && laser_on_jumps == 0; }
};

struct PlacementResult {
  std::vector<PlacementCandidate> candidates;  ///< ranked, best first (verified ones first)
  std::size_t screened = 0;                    ///< placements screened (per target)
  std::size_t path_screened = 0;               ///< placements path-screened
  std::size_t sampled_targets = 0;             ///< targets per screen
  double seconds = 0;
  std::vector<std::string> notes;
};

/// What plan_regions needs to plan the part's regions (the pipeline's intermediate results).
struct PlacementInputs {
  const Plan* plan = nullptr;             ///< the plan without regions (n = 1): its points and targets
  const PointCloud* part = nullptr;       ///< the part cloud, part frame
  const NeighbourIndex* index = nullptr;
  const Slices* slices = nullptr;
  PlanParams plan_params;                 ///< as the pipeline planned with (model set)
};

/// Screens one placement (part_to_robot) for the given targets (part frame) and set-up (model, tool,
/// reach limits, max_regions; setup.part_to_robot is ignored).
PlacementScreen screen_placement(const std::vector<Target>& targets, const RobotSetup& setup,
                                 const Eigen::Isometry3d& part_to_robot);

/// The whole search (see the file comment). Throws Error for bad parameters (a step <= 0, min > max,
/// more than 20000 grid placements, no inputs).
PlacementResult search_placement(const PlacementInputs& in, const RobotSetup& base, const PlacementParams& params);

/// A small change of the current placement (setup.part_to_robot) that reaches every target.
struct PlacementAdvice {
  double closer_mm = 0;   ///< horizontal move towards the robot (negative: away)
  double up_mm = 0;       ///< vertical move (negative: down)
  double distance_mm = 0; ///< the part's base centre from the robot's axis 1 after the move
  double height_mm = 0;   ///< its base plane height after the move
  int regions = 0;        ///< regions the screen needs there
  Eigen::Isometry3d part_to_robot = Eigen::Isometry3d::Identity();
  std::string text;       ///< one line for the console and the notes
};

/// Screens moves of the part by up to +-600 mm towards/away from the robot and +-400 mm up/down
/// (100 mm steps, on at most 300 targets) and returns the smallest one (fewest regions, then the
/// shortest move) that reaches every screened target; nothing when none does. Cheap (screening
/// only, ~100 placements); the advice is verified only by planning it.
/// lift_mm: each screened target is also screened lifted by it along its tool axis (plan.approach_mm).
std::optional<PlacementAdvice> advise_placement(const std::vector<Target>& targets, const RobotSetup& setup,
                                                double lift_mm = 50);

/// placement.yaml: part_to_robot (4 rows of 4, mm) and the candidate's figures, with comments.
std::string placement_to_yaml(const PlacementCandidate& c, const PlacementParams& params, const std::string& robot_model);
/// Reads a placement.yaml's part_to_robot. Throws Error naming the file (not found, not YAML, no or a
/// bad part_to_robot: not 16 finite numbers, not a rigid transform, translation beyond 100 m).
Eigen::Isometry3d read_placement_file(const std::filesystem::path& yaml);

}  // namespace cleanpath
