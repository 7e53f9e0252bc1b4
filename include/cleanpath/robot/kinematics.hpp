#pragma once
// Forward and analytic inverse kinematics of ortho-parallel robots with a spherical wrist (OPW:
// Brandstötter, Angerer, Hofbaur 2014, "An analytical solution of the inverse kinematics problem of
// industrial serial manipulators with an ortho-parallel basis and a spherical wrist"), written here
// from the paper, plus ABB joint conventions and confdata. Units: mm and radians.
//
// Model (the OPW paper's geometry, its joint angles theta): axis 1 vertical through the base origin;
// axis 2 at (a1, b, c1) in the frame turned by theta1; lower arm c2; forearm c3 with the lateral
// offset a2 (the wrist centre is at a2 along x, c3 along z from axis 3 when theta2 = theta3 = 0);
// spherical wrist z-y-z (axes 4, 5, 6); flange c4 beyond the wrist centre along axis 6.
//   flange = Rz(t1) T(a1,b,c1) Ry(t2) T(0,0,c2) Ry(t3) T(a2,0,c3) Rz(t4) Ry(t5) T(0,0,c4) Rz(t6)
// The controller's joint angles J (the ABB convention, what the teach pendant shows) relate to the
// model's by theta_i = sign_i * J_i - offset_i; for ABB IRB 6700 all signs are +1 and offset_3 is
// -90 deg (ABB's zero has the forearm horizontal). All joints zero (ABB) puts the flange at
// (a1 + c3 + c4, b, c1 + c2 - a2), its z axis along base +x and its x axis along base -z
// (quaternion [0.7071, 0, 0.7071, 0]): ABB's tool0 at the calibration position, flange facing
// forward. For the IRB 6700-200/2.60 that is (1662.5, 0, 2105) mm.
//
// Limits: only the 6-axis OPW family (no 7th axis, no track, no external axes); b is modelled but
// untested (0 for every robot in the table); the link lengths are the nominal data-sheet values
// (no absolute-accuracy calibration of the robot itself).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace cleanpath {

using Joints = std::array<double, 6>;  ///< radians, controller (ABB) convention

/// OPW link parameters (mm), named as in Brandstötter et al. 2014, Fig. 1.
struct OpwGeometry {
  double a1, a2, b, c1, c2, c3, c4;
};

struct RobotModel {
  std::string name;       ///< e.g. "IRB6700-200/2.60"
  OpwGeometry geometry;   ///< mm
  Joints offsets{};       ///< theta = sign * J - offset (radians)
  Joints lower{}, upper{};  ///< joint limits, controller convention (radians)
  std::array<int, 6> signs{1, 1, 1, 1, 1, 1};
  Joints max_speed{};  ///< axis speeds (rad/s, data sheet), for joint-move time estimates
};

/// The table of supported robots, one row each: ABB IRB 6700-200/2.60, -235/2.65 and -150/3.20
/// (data-sheet link lengths; axis 3 offset -90 deg; limits J1 +-170, J2 -65/+85, J3 -180/+70,
/// J4 +-300, J5 +-130, J6 +-360 deg).
const std::vector<RobotModel>& robot_models();
/// The row named `name` (e.g. "IRB6700-200/2.60"; case and spaces ignored, so "irb 6700-200/2.60"
/// works). Throws Error listing the known names.
const RobotModel& robot_model(const std::string& name);

/// Estimated time of a joint move (MoveAbsJ / MoveJ) between two joint positions at full axis
/// speed: the slowest axis's travel over its data-sheet speed, plus 0.5 s for acceleration and
/// settling; 0 for no motion. An estimate for cycle times, not a motion simulation.
double joint_move_time_s(const RobotModel& robot, const Joints& from, const Joints& to);

/// Flange (tool0) pose in the base frame.
Eigen::Isometry3d forward(const RobotModel& robot, const Joints& joints);
/// Wrist centre (intersection of axes 4, 5, 6) in the base frame.
Eigen::Vector3d wrist_centre(const RobotModel& robot, const Joints& joints);

/// The 8 OPW branches, indexed by their ABB cfx number (see abb_confdata): bit 2 wrist centre
/// behind axis 1, bit 1 wrist centre behind the lower arm, bit 0 J5 negative. A branch without a
/// real solution (pose out of reach for that arm configuration) is empty. Angles in (-pi, pi];
/// not filtered by joint limits (J4 and J6, whose ranges exceed one turn, may also be reached at
/// +-2 pi from the returned angle; reachability.hpp picks the turn).
/// At a wrist singularity (J5 = 0 or 180 deg) only J4 + J6 is defined: the branch is given J4 = 0
/// (its wrist-flipped twin J4 = 180 deg) and J6 carries the rotation.
std::array<std::optional<Joints>, 8> inverse_branches(const RobotModel& robot, const Eigen::Isometry3d& flange);
/// All real solutions (at most 8), in branch order, not limit-filtered.
std::vector<Joints> inverse(const RobotModel& robot, const Eigen::Isometry3d& flange);

/// True when every joint is inside its limits (1e-9 rad slack for rounding).
bool within_limits(const RobotModel& robot, const Joints& joints);
/// Smallest distance (radians) of any joint from its nearer limit; negative when outside.
double limit_margin(const RobotModel& robot, const Joints& joints);

/// ABB confdata [cf1, cf4, cf6, cfx]: cf1, cf4, cf6 the quarter-revolution index floor(J/90 deg) of
/// J1, J4, J6; cfx = 4 * (wrist centre behind axis 1) + 2 * (wrist centre behind the lower arm) +
/// (J5 < 0), as in ABB's RAPID reference (confdata). "Behind axis 1": the wrist centre's coordinate
/// along the arm plane's forward direction (base x turned by J1) is negative. "Behind the lower
/// arm": the wrist centre is on the far side of the line through axes 2 and 3 from the forward
/// direction, i.e. sin(theta3 + atan2(a2, c3)) < 0 — the exact boundary between the two elbow
/// solutions of the inverse kinematics (for the IRB 6700-200/2.60, J3 < -80.07 deg rather than the
/// J3 < -90 deg of a forearm without offset).
std::array<int, 4> abb_confdata(const RobotModel& robot, const Joints& joints);
/// cfx alone (0..7), the branch index of inverse_branches.
int arm_configuration(const RobotModel& robot, const Joints& joints);

/// Degrees <-> radians helpers for the joint arrays people read.
Joints joints_from_deg(const std::array<double, 6>& deg);
std::array<double, 6> joints_to_deg(const Joints& rad);

}  // namespace cleanpath
