#pragma once
// A robot program in controller-neutral form, and the one interface every dialect implements
// (post/rapid.hpp, krl.hpp, urscript.hpp, csv.hpp). Built by robot/ from a Path and the robot data;
// a dialect only formats it, it decides nothing.
//
// Frames and units: positions in mm, orientations unit quaternions [w, x, y, z]. Targets are the
// TCP (the laser focal point) in the WORK OBJECT frame (the part frame); `base_to_wobj` places the
// work object in the robot base frame (from the calibration). `tcp` is the TCP in the flange frame.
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
};

/// One routine per region (robot/regions): the operator turns the part by `turn_deg` about its axis
/// (or the turntable does, when `turntable`) before it runs.
struct Routine {
  std::string name;  ///< identifier-safe, e.g. "region_1"
  double turn_deg = 0;
  std::vector<ProgramTarget> targets;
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
  bool turntable = false;
  std::string laser_signal = "doLaserOn";  ///< RAPID digital output that switches the laser
  int laser_output = 1;  ///< KRL $OUT[n] and URScript set_digital_out(n) index of the laser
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
