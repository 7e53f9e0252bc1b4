#pragma once
// The safety gate (issue 8): before any robot program is written, every target is checked. A plan
// that fails writes plan.json and report.html with the failures marked, and no program (the CLI exits
// 3) unless the user forces it, in which case the program's header lists every violation.
//
// Checks, per target:
//  - finite: position, orientation (unit quaternion), speed;
//  - reach: reachable by the robot and inside its joint limits (when the robot stage ran);
//  - standoff: clean targets' focal point within standoff_tol_mm of the part's surface model, on
//    either side (the tool point therefore at L +- tol; verify/coverage.hpp measures it). Every
//    clean target is judged: one with no standoff measured (NaN) is a violation, never skipped;
//  - incidence: clean targets' tool axis within max_incidence of the model's surface normal;
//  - unscanned: with the model, no laser-on (or dwelling) clean target over surface the scan did
//    not measure, unless params.allow_unmeasured (plan.unscanned = revolve);
//  - beam: with the model, the beam of a laser-on target, from the tool point to 5 mm before its
//    focal point, never inside the part (a focal point behind the shell is fired THROUGH it);
//  - clearance: no scan point closer than clearance_mm to the tool point or to the laser head's body,
//    a cylinder of head_radius_mm from the tool point back along the tool axis for head_length_mm;
//    with the model, the same for the model's surface (so a head inside the part is refused even
//    where the scan has no point);
//  - workspace: tool point and focal point inside the box (robot frame), when given;
//  - joint_step: no laser-on move (the move ENDING at a target with laser on, plan/path.hpp) steps
//    any joint by more than max_joint_step_deg (issue 14: a wrist flip under the laser turns the
//    tool on one spot of the part); a larger step on a laser-off move is a reorientation with the
//    laser off, allowed (reported by the robot stage).
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"
#include "cleanpath/plan/path.hpp"
#include "cleanpath/plan/surface_model.hpp"
#include "cleanpath/preprocess/neighbours.hpp"

namespace cleanpath {

struct WorkspaceBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();  ///< robot frame (mm)
};

struct SafetyParams {
  double standoff_tol_mm = 1.0;     ///< safety.standoff_tol_mm
  double max_incidence_rad = 10 * 3.14159265358979323846 / 180;  ///< safety.max_incidence_deg
  double head_radius_mm = 60;       ///< tool.head_radius_mm
  double head_length_mm = 250;      ///< tool.head_length_mm
  double clearance_mm = 20;         ///< safety.clearance_mm
  std::optional<WorkspaceBox> workspace;  ///< safety.workspace
  bool allow_unmeasured = false;    ///< plan.unscanned = revolve: laser on over unscanned surface allowed
  double max_joint_step_deg = 30;   ///< robot.max_joint_step_deg: largest joint step of a laser-on move
};

/// Per target, what the robot stage found (absent: not evaluated).
struct TargetRobotCheck {
  bool reachable = true;
  bool within_limits = true;
  double step_deg = 0;   ///< largest joint change (deg) of the move ending here (0: first target of a routine)
  int step_joint = -1;   ///< that joint, 0..5 (-1: none)
  bool laser_on = false; ///< that move is laser-on (the move is judged laser-on when this or Target::laser says so)
};

struct Violation {
  std::size_t target = 0;
  std::string check;   ///< finite | reach | limits | joint_step | standoff | incidence | unscanned | beam | clearance | workspace
  std::string detail;  ///< one line with the numbers
};

struct SafetyReport {
  std::vector<Violation> violations;  ///< ordered by target, then check
  /// Failures of the plan as a whole (the coverage gate, job/pipeline.hpp), one line each.
  std::vector<std::string> plan_failures;
  std::size_t targets = 0;
  bool ok() const { return violations.empty() && plan_failures.empty(); }
  /// Counts per check, e.g. "2 standoff, 1 clearance"; "all N targets pass" when ok.
  std::string summary() const;
};

/// target_standoff_mm / target_incidence_deg: per target (verify/coverage; NaN for a clean target is
/// a violation). robot: per target or empty. model (optional): the part's surface model for the
/// unscanned, beam and model-clearance checks; target_measured (optional, with the model): per
/// target, whether the surface under it was scanned. Deterministic.
SafetyReport check_plan(const PointCloud& part_cloud, const NeighbourIndex& index, const Path& path,
                        const std::vector<double>& target_standoff_mm, const std::vector<double>& target_incidence_deg,
                        const std::vector<TargetRobotCheck>& robot, const Eigen::Isometry3d& part_to_robot,
                        const SafetyParams& params, const SurfaceModel* model = nullptr,
                        const std::vector<std::uint8_t>* target_measured = nullptr);

}  // namespace cleanpath
