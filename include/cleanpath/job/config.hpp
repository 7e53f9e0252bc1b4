#pragma once
// The job: one YAML file drives every stage. Every key has a default; `--set key=value` on the
// command line overrides the file. Units in the file are what people edit: mm and degrees (the
// stages take radians). Unknown keys are rejected with the nearest known key as a suggestion;
// values out of range are rejected naming the key.
//
//   preprocess:
//     voxel_mm: 3
//   segment:
//     h_mm: 100
//     theta_deg: 36.87

#include <Eigen/Geometry>
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cleanpath/align/align.hpp"
#include "cleanpath/plan/plan.hpp"
#include "cleanpath/align/outer_skin.hpp"
#include "cleanpath/preprocess/preprocess.hpp"
#include "cleanpath/segment/segment.hpp"

namespace cleanpath {

/// robot.*: which robot, where the part is (calibration), how the path may be adapted to it.
struct RobotConfig {
  std::string model = "IRB6700-200/2.60";
  std::optional<Eigen::Isometry3d> scan_to_robot;  ///< robot.calibration (file or inline 4x4); none: no robot stage
  std::string calibration_source;                  ///< the file, or "inline"
  std::optional<double> calibration_rms_mm;        ///< the RMS the calib.yaml recorded (none: inline or an old file)
  /// robot.placement: a placement.yaml from `cleanpath place` (its part_to_robot): a nominal cell,
  /// planned when robot.calibration is null (both set: an error), every output marked NOT CALIBRATED.
  std::optional<Eigen::Isometry3d> placement;
  std::string placement_source;  ///< the placement file
  double max_joint_step_deg = 30;
  double roll_step_deg = 180;
  int regions = 0;      ///< 0 = as few as reach allows
  int max_regions = 16;  ///< robot.max_regions (16: the 30 deg head near the apex of a full scan needs 9, issue 14)
  bool turntable = false;
  double turn_time_s = 120;  ///< robot.turn_time_s: time to turn the part between regions (cell cycle time)
  std::array<double, 6> home_deg{0, -20, 20, 0, 60, 0};  ///< robot.home_deg (ABB joint convention)
  double escape_mm = 300;  ///< robot.escape_mm: joint moves start and end this far out along the tool axis
};
/// turntable.*: the external axis under the part (used when robot.turntable is true).
struct TurntableConfig {
  std::string unit = "STN1";
  bool coordinated = false;  ///< turntable.mode: indexed | coordinated
  /// turntable.axis [x, y, z, dx, dy, dz] in the robot base (mm; a point on the axis and its upward
  /// direction); none: the fitted part axis through the calibration.
  std::optional<std::array<double, 6>> axis;
  double min_deg = -360, max_deg = 360;  ///< turntable.limits_deg
  double speed_deg_s = 60;
};
/// tool.* beyond tool.focal_mm (which lives in PlanParams).
struct ToolConfig {
  std::optional<Eigen::Vector3d> tcp_mm;  ///< TCP (focal point) in the flange frame; none: [0, 0, head_length + focal]
  /// tool.tcp [x, y, z, qw, qx, qy, qz]: a measured 6-DOF TCP in the flange frame (mm; the tool z is
  /// the beam, pointing from the head to the focal point); overrides tcp_mm and mount_tilt_deg.
  std::optional<std::array<double, 7>> tcp;
  double mount_tilt_deg = 0;  ///< the head's beam axis turned from the flange z about the flange y
  double mass_kg = 15;
  double head_radius_mm = 60;
  double head_length_mm = 250;
};
/// output.*: which programs, and their controller settings.
struct OutputConfig {
  std::vector<std::string> formats = {"rapid", "krl", "urscript", "csv"};
  double zone_mm = 1;
  std::string laser_signal = "doLaserOn";  ///< RAPID digital output
  std::string laser_ready;                 ///< RAPID digital input waited on before the first laser-on ("" none)
  int krl_laser_out = 1;                   ///< KRL $OUT[n]
  int krl_laser_ready_in = 0;              ///< KRL $IN[n] waited on (0 none)
  int urscript_laser_out = 1;              ///< URScript standard digital output
  int urscript_laser_ready_in = -1;        ///< URScript standard digital input waited on (-1 none)
  bool plan_json_compact = true;  ///< output.plan_json: compact (no whitespace; the same values) | full (indented)
  bool surface_ply = false;       ///< output.surface_ply: write the report's cloud (surface.ply) beside plan.json
};
/// safety.*: the gate of verify/validation.hpp (head size from tool.*).
struct SafetyConfig {
  double standoff_tol_mm = 1;
  double max_incidence_deg = 10;
  double clearance_mm = 20;
  double max_calibration_rms_mm = 1;  ///< a calib.yaml recording a larger RMS is refused (check_calibration_limit)
  double min_coverage = 0.995;  ///< the coverage gate: a plan covering less of the measured surface is refused
  /// Never a PASS for part of the part (issue 26): a plan whose outer-skin or base step removed more
  /// than this share of the part (job/pipeline.hpp RemovalCheck) is refused; 1 accepts any.
  double max_removed_fraction = 0.2;
  std::optional<std::array<double, 6>> workspace;  ///< [xmin, ymin, zmin, xmax, ymax, zmax], robot frame
};

/// The size of the part a robot cell can clean, checked on the preprocessed cloud before the
/// costly stages (align, segment, plan scale with the part's size, not only its points).
struct PartSizeLimits {
  double min_mm = 50;     ///< smallest extent (the largest side of the cloud's bounding box)
  double max_mm = 10000;  ///< largest extent: beyond any robot cell (an IRB 6700 reaches 2.6 m)
  /// The unit the scan was read in, in mm (--units: 1, 1000, 25.4), for the hint; not a job key.
  double read_unit_mm = 1;
};

struct JobConfig {
  PartSizeLimits part_size;  ///< scan.min_size_mm, scan.max_size_mm
  PreprocessParams preprocess;
  OuterSkinParams outer_skin;  ///< preprocess.outer_skin (applied after preprocess, before align)
  AlignParams align;
  SegmentParams segment;
  PlanParams plan;  ///< also tool.focal_mm and laser.*; plan.process.line_mm/field_w_mm follow segment.h_mm/w_mm
  RobotConfig robot;
  TurntableConfig turntable;
  ToolConfig tool;
  SafetyConfig safety;
  OutputConfig output;
  std::filesystem::path source;  ///< the YAML file it came from (empty: defaults only)
};

/// One key of the job file: dotted name, what it means, its default as YAML text.
struct JobKeyInfo {
  std::string name;
  std::string doc;
  std::string default_value;
};
/// Every key with its current value in `job` as YAML text, in file order.
std::vector<std::pair<std::string, std::string>> job_values(const JobConfig& job);
/// Every key, in file order.
std::vector<JobKeyInfo> job_keys();
/// The keys whose value in `job` differs from the default (`JobConfig{}`), with the value as YAML
/// text, in file order (the order of job_keys()): what a program header and plan.json say about the
/// job. Empty when every key is at its default.
std::vector<std::pair<std::string, std::string>> job_changes(const JobConfig& job);

/// Loads a job YAML file over the defaults. Throws Error naming the file and key on any problem.
JobConfig load_job(const std::filesystem::path& path);
/// Parses a job from YAML text (`origin` names it in errors).
JobConfig parse_job(const std::string& yaml_text, const std::string& origin);
/// Applies one `key=value` override (value is YAML: 3, true, [1,0,0], "text").
void apply_override(JobConfig& job, const std::string& assignment);
/// The job as YAML with every key, its current value and a comment saying what it does.
std::string job_to_yaml(const JobConfig& job);

}  // namespace cleanpath
