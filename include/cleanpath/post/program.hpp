#pragma once
// A robot program in controller-neutral form, and the one interface every dialect implements
// (post/rapid.hpp, krl.hpp, urscript.hpp, csv.hpp). Built by robot/ from a Path and the robot data;
// a dialect only formats it, it decides nothing.
//
// Frames and units: positions in mm, orientations unit quaternions [w, x, y, z]. Targets are the
// TCP (the laser focal point) in the WORK OBJECT frame (the part frame); `base_to_wobj` places the
// work object in the robot base frame (from the calibration). `tcp` is the TCP in the flange frame.
//
// With a turntable (Program::turntable.present) the work object sits on the table: targets are in
// the part frame and carry the table angle (ProgramTarget::table_deg, about the table axis, the z
// of turntable.base_to_table); the robot-base pose of a target is
//   base_to_table * Rz(table_deg) * base_to_table^-1 * base_to_wobj * target.
// Without one, targets of a turned region are already turned into the fixed work object
// (Routine::turn_deg says where the operator turns the part to).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

namespace cleanpath {

struct ProgramTarget {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< TCP in the work object frame (mm)
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  ///< tool frame in wobj frame
  std::array<double, 6> joints_deg{};  ///< IK solution (ABB joint convention), for confdata / KRL S,T
  std::array<int, 4> conf{};           ///< ABB confdata cf1, cf4, cf6, cfx
  double speed_mm_s = 100;             ///< TCP speed of the move that ends here
  bool laser = false;                  ///< laser on during the move that ends here
  bool fine = false;                   ///< stop point (else fly-by with the program's zone)
  double dwell_s = 0;                  ///< wait here with the laser on (step mode)
  std::string kind = "clean";          ///< clean | transition | approach | retract (comments)
  int layer = -1;
  double table_deg = 0;                ///< turntable angle at this target (Program::turntable.present)
};

/// One routine per region (robot/regions). `turn_deg` is ABSOLUTE: the angle the part stands at
/// for this routine, counter-clockwise seen from the apex, from where it stood at calibration (its
/// azimuth-zero mark at the 0 deg mark of the fixture), so a restart after a stop asks for the
/// right angle. The turntable drives it (targets' table_deg); without one the operator is asked.
struct Routine {
  std::string name;  ///< identifier-safe, e.g. "region_1"
  double turn_deg = 0;
  /// Joint move to Program::home_deg before the routine's first target: at the start, when the arm
  /// configuration (cfx) differs from the previous routine's, and before a manual turn.
  bool home_before = false;
  std::vector<ProgramTarget> targets;
};

/// A single-axis turntable (e.g. an ABB IRBP positioner) carrying the part on its symmetry axis,
/// driven by the program as an external axis (RAPID eax_a of mechanical unit `unit`, KRL E1).
struct Turntable {
  bool present = false;
  /// The table turns during the cleaning (each target its own angle; the work object moves with
  /// the table), else only between routines (indexed: one angle per routine).
  bool coordinated = false;
  std::string unit = "STN1";  ///< RAPID mechanical unit (ActUnit / DeactUnit, wobjdata ufmec)
  /// The table's base frame in the robot base frame: its z is the rotation axis (positive angles
  /// counter-clockwise about it), its origin on the axis. What the controller's base frame of the
  /// unit must be calibrated to.
  Eigen::Isometry3d base_to_table = Eigen::Isometry3d::Identity();
};

struct ToolData {
  std::string name = "tLaser";
  Eigen::Vector3d tcp_mm = Eigen::Vector3d(0, 0, 500);  ///< TCP in the flange frame
  Eigen::Quaterniond tcp_orientation = Eigen::Quaterniond::Identity();
  double mass_kg = 15;
  Eigen::Vector3d cog_mm = Eigen::Vector3d(0, 0, 150);
};

struct Program {
  std::string name = "cleanpath";  ///< module / program name (identifier-safe)
  std::string robot_model;         ///< e.g. "IRB6700-200/2.60"
  ToolData tool;
  std::string wobj_name = "wRadome";
  Eigen::Isometry3d base_to_wobj = Eigen::Isometry3d::Identity();
  double zone_mm = 1.0;            ///< fly-by zone radius on non-fine targets
  double travel_speed_mm_s = 250;  ///< approach / retract moves
  bool conf_off = true;            ///< RAPID ConfL\Off
  bool sing_wrist = true;          ///< RAPID SingArea\Wrist
  Turntable turntable;
  /// Home position (joints, degrees, ABB convention): MoveAbsJ there at start and end, before a
  /// manual turn and between routines of different arm configurations.
  std::array<double, 6> home_deg{0, -20, 20, 0, 60, 0};
  std::string laser_signal = "doLaserOn";  ///< RAPID digital output that switches the laser
  std::string laser_ready;    ///< RAPID digital input waited on before the first laser-on ("" none)
  int laser_output = 1;       ///< KRL $OUT[n] of the laser
  int laser_ready_input = 0;  ///< KRL $IN[n] waited on before the first laser-on (0 none)
  int ur_laser_output = 1;       ///< URScript standard digital output of the laser (0..7)
  int ur_laser_ready_input = -1;  ///< URScript standard digital input waited on (0..7, -1 none)
  std::vector<std::string> header;  ///< comment lines: version, job, scan, date, metrics, warnings
  /// A one-line mark that EVERY file of every dialect carries when non-empty (a program written
  /// with --force past a failed safety gate): the RAPID main and secondary modules, KRL .src and
  /// .dat, URScript, and a leading `# ` line in CSV (a CSV reader that does not skip comments
  /// stops there, which is what a forced program deserves).
  std::string warning;
  std::vector<Routine> routines;
};

/// One generated file, path relative to the dialect's output folder (e.g. "cleanpath.mod").
struct PostFile {
  std::string name;
  std::string content;
};

/// The name RAPID gives target `index` (0-based) of routine `routine` (0-based, the position in
/// Program::routines): "p<routine+1>_<index+1>", e.g. p2_545. The report and plan.json name
/// targets this way too, so an operator finds a violation's target in the program.
std::string rapid_target_name(std::size_t routine, std::size_t index);

/// Dialect names: "rapid", "krl", "urscript", "csv".
std::vector<std::string> post_dialects();
/// Formats the program in one dialect. Throws Error for an unknown dialect or an unrepresentable
/// program (non-finite number, empty routine).
std::vector<PostFile> post_program(const Program& program, const std::string& dialect);

}  // namespace cleanpath
