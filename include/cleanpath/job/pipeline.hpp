#pragma once
// The pipeline that composes the stages for one job: preprocess (2.1.2) -> align (2.1.3) -> segment
// (2.2) -> plan (2.3) -> robot (2.3.1: regions, reachability; with a calibration) -> verify (coverage,
// safety gate). Each stage is the free function of its header; this only wires them together,
// keeps every intermediate result (for the outputs and the report) and times each stage.
#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cleanpath/align/base.hpp"
#include "cleanpath/align/frame.hpp"
#include "cleanpath/align/outer_skin.hpp"
#include "cleanpath/cloud/point_cloud.hpp"
#include "cleanpath/job/config.hpp"
#include "cleanpath/plan/plan.hpp"
#include "cleanpath/plan/touch_up.hpp"
#include "cleanpath/preprocess/neighbours.hpp"
#include "cleanpath/preprocess/preprocess.hpp"
#include "cleanpath/robot/placement.hpp"
#include "cleanpath/robot/regions.hpp"
#include "cleanpath/segment/layers.hpp"
#include "cleanpath/segment/segment.hpp"
#include "cleanpath/verify/coverage.hpp"
#include "cleanpath/verify/validation.hpp"

namespace cleanpath {

/// What the scan did not measure (the model's support map, verify/coverage.hpp samples).
struct UnscannedSummary {
  double area_m2 = 0;
  double azimuth_begin_deg = 0, azimuth_end_deg = 0;  ///< part frame; end > begin, end - begin <= 360
  double z_min_mm = 0, z_max_mm = 0;
};
/// Summarises the unmeasured samples.
UnscannedSummary unscanned_summary(const SurfaceSamples& samples);
/// "0.812 m2 the scan did not measure (azimuth 95..283 deg, height 0..1146 mm)".
std::string describe(const UnscannedSummary& u);
/// Unscanned area below this (a few samples along the rim's edge) is kept in plan.json but not
/// announced in the notes, the console and the program headers (m², = 10 cm²).
inline constexpr double kReportedUnscannedM2 = 0.001;

/// Never a PASS for part of the part (issue 26): what the outer-skin and base steps removed, judged.
/// The removed points are put back beside the part (final part frame) and the skin's walk
/// (align/base.hpp) run on them all: where it goes on more than max(20 mm, 5 bins) below the rim the
/// plan starts at, the removed points on that skin were the part (a base plane placed too high cut
/// it). Points removed from inside the outer skin count too when no second sheet shows it was the
/// inside of a shell. The share is of points, which after the voxel grid stand for about equal areas.
struct RemovalCheck {
  std::size_t part_points = 0;          ///< the part the plan is made for
  std::size_t removed_points = 0;       ///< below the rim (the stand) or the outer-skin step's base plane
  std::size_t inner_sheet_points = 0;   ///< the inner skin and rim face of a shell (a second sheet found)
  std::size_t part_removed_points = 0;  ///< removed points that were the part
  double part_removed_fraction = 0;     ///< of the part's points with them
  double skin_continues_to_mm = 0;      ///< < 0: the skin goes on down to this height below the rim
  bool refused = false;                 ///< part_removed_fraction > safety.max_removed_fraction
  /// "removed: N of M points (X %, ~A m2) were part of the part ..." (area_per_point_mm2: the
  /// model's area over the part's points).
  std::string describe(double area_per_point_mm2, double max_fraction) const;
};
RemovalCheck check_removals(const PointCloud& part, const std::vector<Eigen::Vector3f>& removed,
                            const OuterSkinResult& outer_skin, double max_fraction);

struct JobResult {
  std::string scan_name;    ///< the scan file (or a description), for reports and program headers
  std::size_t scan_points = 0;
  PreprocessResult pre;     ///< pre.cloud: after the outer skin step when it removed points
  /// The outer skin step (preprocess.outer_skin; its `cloud` emptied, the kept points are pre.cloud):
  /// what was removed (points inside the outer skin and below the base plane, area estimate) and
  /// the wall thickness. Default (points_in 0) when the step is off.
  OuterSkinResult outer_skin;
  Frame frame;              ///< its origin on the base rim (base)
  /// The base rim (align/base.hpp): the rim height the frame moved to and what lay below it (the
  /// stand: outliers under the rim, a fixture ring, a table), removed from pre.cloud and part.
  BaseFit base;
  RemovalCheck removal;     ///< whether the removals (outer skin, base) took part of the part
  PointCloud part;          ///< the filtered cloud in the part frame
  Slices slices;
  std::unique_ptr<NeighbourIndex> index;  ///< over `part`, shared by planning and verification
  std::unique_ptr<SurfaceModel> model;   ///< the part's surface model over `part` (plan and verify)
  std::size_t support_points = 0;         ///< points the outlier removal dropped that lie on the model (its support)
  Plan plan;
  Eigen::Isometry3d part_to_robot = Eigen::Isometry3d::Identity();  ///< identity until calibration
  RobotSetup robot_setup;
  std::optional<RegionsResult> robot;  ///< with a calibration (or a placement): regions, reachability (plan is robot->plan)
  /// robot.placement: the placement file the robot frame came from (empty: a calibration or none);
  /// then NOT CALIBRATED stands in the notes, plan.json, the report and every program header.
  std::string nominal_placement;
  /// When targets are unreachable: the small move of the part that would reach them (screened).
  std::optional<PlacementAdvice> placement_advice;
  CoverageResult coverage;
  std::vector<double> layer_coverage;  ///< per layer (by height): covered share of its measured model area
  double apex_coverage = 0;            ///< the same for the top 5 % of the part's height
  UnscannedSummary unscanned;
  std::vector<UncoveredPatch> uncovered;  ///< the measured surface no footprint covers, largest first
  TouchUpResult touch_up;                 ///< the touch-up pass (plan.touch_up), all rounds; empty when none was needed
  std::vector<double> touch_up_coverage;  ///< coverage_fraction after each kept touch-up round (its size: the rounds)
  /// The galvo line length the focus layering found in focus on average, when well under segment.h_mm
  /// (5 mm steps; 0: none to suggest), and the advice line (also in the plan's notes).
  double suggested_line_mm = 0;
  std::vector<std::string> plan_advice;
  double coverage_before_touch_up = 0;    ///< coverage_fraction of the plan before the touch-up pass
  bool touch_up_enabled = false;          ///< plan.touch_up as the job set it
  double touch_up_min_mm2 = 0;            ///< plan.touch_up_min_mm2 as the job set it
  UnscannedPolicy unscanned_policy = UnscannedPolicy::skip;  ///< plan.unscanned the plan followed
  SafetyReport safety;
  CellMoves cell;  ///< the moves outside the path (home, region changes), with a robot
  std::vector<StageStats> stages;  ///< every stage's points in/out and wall time, in order
};

/// One line on how the cell runs the program: who turns the part (operator to absolute angles,
/// an indexed or a coordinated turntable), the home moves, the time between regions. Empty
/// without a robot stage.
std::string describe_cell(const JobResult& r);

/// The robot set-up the job describes (model, TCP, reach limits; part_to_robot from the frame).
RobotSetup robot_setup(const JobConfig& job, const Frame& frame);
/// The tool data of the programs.
ToolData tool_data(const JobConfig& job);
/// The meridian profile of the surface model (heights every 0.25 mm, closed on the axis), on which
/// the focus layering plans its rings (segment/layers.hpp).
Profile model_profile(const SurfaceModel& model);
/// The segmentation's parameters: segment.*, with the laser's depth of focus and incidence limit
/// (the focus layering's).
SegmentParams segment_params(const JobConfig& job);
/// The footprint model's parameters (verify/coverage.hpp) of the job.
CoverageParams coverage_params(const JobConfig& job);
/// The safety gate's parameters.
SafetyParams safety_params(const JobConfig& job);

/// The job's plan parameters with the process geometry tied to the segmentation (line = h, field = w).
PlanParams effective_plan_params(const JobConfig& job);

/// Refuses a robot.calibration file whose recorded RMS (calib.yaml `rms_mm`) is above
/// safety.max_calibration_rms_mm: an Error naming the calibration file, its RMS and the limit. A
/// file recording no RMS (hand-written, older) and an inline matrix pass unchecked.
void check_calibration_limit(const JobConfig& job);

/// Refuses a job setting both robot.calibration and robot.placement (an Error naming both keys).
void check_robot_frame(const JobConfig& job);
/// "NOT CALIBRATED: nominal placement from FILE" (program headers, notes).
std::string not_calibrated_line(const std::string& placement_source);

/// Refuses a cloud whose extent (the largest side of its axis-aligned bounding box) is below
/// limits.min_mm or (with check_max) above limits.max_mm: an Error naming `name`, the extent, the
/// key and, when another unit puts the part in range (a millimetre scan read with --units m is 1000
/// times too large), the --units that would. run_pipeline checks the raw scan against the minimum
/// (outliers only enlarge the box) and the preprocessed cloud against both, before align.
void check_part_size(const PointCloud& cloud, const std::string& name, const PartSizeLimits& limits,
                     bool check_max = true);

/// What run_pipeline tells its caller while it runs (a console that streams, issue 19): `begin`
/// when a stage starts (its name, as in the stage table; "surface model" for the model the plan
/// stage's time includes), `end` with each row of JobResult::stages as soon as that stage has ended
/// (the preprocessing's rows when the preprocessing ends). Either may be empty. Called on the
/// calling thread.
struct StageEvents {
  std::function<void(const std::string& stage)> begin;
  std::function<void(const StageStats& stage)> end;
};
/// What a stage's in and out counts count: {"points", "points"} for the point stages, segment
/// {"points", "slices"}, plan {"slices", "targets"}, robot {"targets", "regions"}, verify {"targets",
/// "violations"}; {"", ""} for a name it does not know.
std::pair<const char*, const char*> stage_units(const std::string& stage);

/// Runs every stage on `scan`. Throws Error (naming the stage's key) for bad parameters and a
/// calibration over its limit (check_calibration_limit) before any work, and for degenerate geometry.
JobResult run_pipeline(const PointCloud& scan, const JobConfig& job, const std::string& scan_name,
                       const StageEvents& events = {});

}  // namespace cleanpath
