#pragma once
// The trajectory (paper 2.3): cleaning points -> tool poses (eq. 18) -> one cubic B-spline per layer
// (eqs. 19-21) -> C1 transitions between layers (eq. 22) -> robot targets, timed by the process model.
//
// Pattern. Layers are visited base -> apex (or apex -> base, `order`). A layer whose region is the
// whole circumference is a CLOSED ring: a periodic cubic B-spline through its tool points, run once
// round from the point nearest (in azimuth) to where the previous layer ended. Within an angular
// region (robot/regions) a layer is an OPEN arc from the region's first to its last azimuth; its end
// points at the region borders are the nearest cleaning pose turned about the part axis to the border
// (exact for a surface of revolution), so the galvo line covers the region edge to edge. Serpentine
// (default) alternates the direction layer by layer; one_way keeps it. A layer with too few cleaning
// points for a curve (closed: < 3, open: < 2, e.g. a pointed apex cap of one slice) is cleaned in
// step mode at its points (stop, dwell h w / area rate, laser on) whatever the mode.
//
// Poses (eq. 18). Q = u + L n: u the cleaning point on the surface, n its outward normal, L the focal
// distance. Tool z = -n; tool x = the travel direction projected perpendicular to z, its sign kept
// from the previous target (a galvo line is symmetric, and a serpentine reversal must not roll the
// wrist by 180 deg); between cleaning points the frame is slerped in the curve parameter.
//
// Transitions (eq. 22, Fig. 11): a cubic from the end of layer k leaving along the layer's end tangent
// to the start of layer k+1 arriving along that layer's start tangent: the tangent direction is
// continuous at both joints. Laser off; speed transition_speed_factor * travel speed.
// Approach and retract: approach_mm back along the tool axis before the first and after the last
// cleaning target, at travel speed, laser off, stop points.
//
// Stations. A cubic through cleaning points 100 mm apart leaves the offset surface between them
// where the ring is tight (near the apex a 4-point ring strays by several mm), and slerping the tool
// axis over such a span misses the normal. So between consecutive cleaning points the planner adds
// surface stations no more than station_spacing_mm apart and with the normal turning no more than
// 4 deg between two (tight rings near the apex): the point interpolated in cylindrical
// coordinates (azimuth, radius, height), moved onto the MEASURED surface with its measured normal
// (plan/cleaning_points.hpp SurfaceProbe). The curve passes through every station; stations are not
// cleaning points (slice -1). Region border stations are probed the same way. With the part's
// surface model (PlanParams::model, plan/surface_model.hpp) the cleaning points and every station
// are put on the model instead, with its normal: the surface the verifier judges the plan against.
//
// Sampling: each curve span between consecutive cleaning points becomes targets with chord deviation
// <= chord_tol_mm and spacing <= max_step_mm (plan/bspline.hpp); the cleaning points themselves are
// targets. Speeds are TCP (focal point) speeds; times are focal-point path length / speed.
#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "cleanpath/plan/bspline.hpp"
#include "cleanpath/plan/cleaning_points.hpp"
#include "cleanpath/plan/path.hpp"
#include "cleanpath/plan/process.hpp"
#include "cleanpath/plan/surface_model.hpp"
#include "cleanpath/segment/segment.hpp"

namespace cleanpath {

enum class Pattern { serpentine, one_way };
/// What to do over surface the scan did not measure (plan/surface_model.hpp, support map):
///  - skip (default): laser off there; a ring whose layer has a large unscanned stretch becomes an
///    open arc over the scanned side (the head does not travel round the blind side);
///  - refuse: plan as the scan allows, and the safety gate refuses every laser-on target over
///    unscanned surface (exit 3);
///  - revolve: clean it too, over the fitted surface of revolution (a part known to be revolved);
///    such targets are marked unmeasured and a warning says so.
enum class UnscannedPolicy { skip, refuse, revolve };
UnscannedPolicy parse_unscanned(const std::string& name);  ///< "skip" | "refuse" | "revolve"
std::string unscanned_name(UnscannedPolicy p);
enum class LayerOrder { base_to_apex, apex_to_base };
Pattern parse_pattern(const std::string& name);       ///< "serpentine" | "one_way"
std::string pattern_name(Pattern p);
LayerOrder parse_layer_order(const std::string& name);  ///< "base_to_apex" | "apex_to_base"
std::string layer_order_name(LayerOrder o);

/// An angular region [begin, end) in azimuth (rad, part frame; end > begin, end - begin <= 2 pi).
struct AzimuthRange {
  double begin = 0, end = 0;
  bool full() const;  ///< the whole circumference
};

struct PlanParams {
  CleaningPointParams points;
  double focal_mm = 300;               ///< tool.focal_mm: L of eq. 18
  Pattern pattern = Pattern::serpentine;
  LayerOrder order = LayerOrder::base_to_apex;
  double travel_speed_mm_s = 250;      ///< plan.travel_speed_mm_s: laser-off moves
  double transition_speed_factor = 0.5;  ///< plan.transition_speed_factor: of the travel speed
  double approach_mm = 50;             ///< plan.approach_mm
  double chord_tol_mm = 0.1;           ///< plan.chord_tol_mm
  double max_step_mm = 20;             ///< plan.max_step_mm
  double station_spacing_mm = 25;      ///< plan.station_spacing_mm: surface stations between cleaning points
  ProcessParams process;               ///< mode and laser
  UnscannedPolicy unscanned = UnscannedPolicy::skip;  ///< plan.unscanned
  double bridge_gap_mm = 30;           ///< plan.bridge_gap_mm (the model's support map)
  bool touch_up = true;                ///< plan.touch_up: the touch-up pass over uncovered patches (plan/touch_up.hpp)
  double touch_up_min_mm2 = 100;       ///< plan.touch_up_min_mm2: smaller uncovered patches are left (and reported)
  int touch_up_rounds = 3;             ///< plan.touch_up_rounds: at most this many touch-up rounds (each on what the last missed)
  /// Not a setting: the part's surface model the pipeline built (nullptr: stations in scan gaps are
  /// skipped and no support map is applied, as before the model existed). Not owned.
  const SurfaceModel* model = nullptr;
};
/// Throws Error naming the key for values out of range.
void validate(const PlanParams& p);

struct PlanMetrics {
  double surface_area_m2 = 0;   ///< area of the slices the plan cleans
  double clean_length_mm = 0;   ///< focal-point path length with the laser on
  double cycle_time_s = 0;
  double clean_time_s = 0;      ///< laser on (moving or dwelling)
  double efficiency_m2_per_h = 0;   ///< the plan's slice area / robot cycle; the pipeline replaces it by the covered area / cell cycle
  double ideal_area_rate_m2_per_h = 0;
  double covered_area_m2 = 0;       ///< verified: area the footprint actually covers (pipeline)
  double laser_on_rate_m2_per_h = 0;  ///< covered area / laser-on time (pipeline)
  double cell_cycle_time_s = 0;     ///< cycle_time_s + moves and part turns between regions (pipeline)
  double region_change_s = 0;       ///< the part of cell_cycle_time_s spent between regions
  double home_move_s = 0;           ///< the part spent on joint moves from and to home (start, end, where needed)
  double utilisation = 0;       ///< clean_time / cycle_time
  std::size_t targets = 0, clean_targets = 0;
  double max_correction_mm = 0, mean_correction_mm = 0;  ///< centroid -> surface projection
};

/// One layer of one region as planned.
struct LayerPlan {
  int layer = 0;
  int region = 0;
  bool closed = false;   ///< a full ring
  bool stepped = false;  ///< too few points for a curve: stop-and-dwell
  bool reversed = false; ///< runs in -azimuth direction
  std::vector<int> points;  ///< indices into Plan::points, in travel order
  std::size_t first_target = 0, end_target = 0;  ///< [first, end) in Path::targets
  BSpline curve;        ///< the layer's tool-point curve (eqs. 19-21); empty control when stepped
  BSpline entry;        ///< the transition into this layer (eq. 22); empty control for the first layer
};

struct Plan {
  std::vector<CleaningPoint> points;
  std::vector<LayerPlan> layers;
  Path path;
  ProcessRates rates;
  PlanMetrics metrics;
  std::vector<std::string> notes;
  std::size_t unscanned_off_targets = 0;  ///< clean targets whose laser was switched off over unscanned surface
  std::size_t arcs_from_unscanned = 0;    ///< layers cut from rings into arcs at an unscanned stretch
};

/// Plans the cleaning of `regions` (empty: one region, the whole circumference) in the part frame.
/// Deterministic. Throws Error for bad params or when no slice has a cleaning point.
Plan plan_path(const PointCloud& part_cloud, const NeighbourIndex& index, const Slices& slices,
               const PlanParams& params, const std::vector<AzimuthRange>& regions = {});

/// Recomputes plan.metrics from its points, layers and path (after the path changed, e.g. by the
/// touch-up pass); the pipeline's verified figures (covered area, cell cycle) are reset to 0.
void update_metrics(Plan& plan);

/// Builds the path from given cleaning points (plan_path minus the point extraction).
Plan plan_from_points(std::vector<CleaningPoint> points, const PointCloud& part_cloud, const NeighbourIndex& index,
                      const Slices& slices, const PlanParams& params, const std::vector<AzimuthRange>& regions = {});

}  // namespace cleanpath
