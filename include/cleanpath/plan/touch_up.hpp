#pragma once
// The touch-up pass (issue 16, beyond the paper): after verification, the patches of measured
// surface that no footprint covered are cleaned by short extra passes, appended to the plan and
// verified with it, so that an operator does not touch them up by hand.
//
// Per spot (an uncovered patch: its azimuth and height range), one or more short arcs along the
// ring through the spot: a ring at the height whose galvo line, in the tangent plane there, reaches
// the spot's meridian extent in focus (segment/layers.hpp focus_reach; a spot taller than one line's
// reach gets evenly spaced arcs), over the spot's azimuth range plus `margin_mm` of arc at each end.
// The stations lie on the surface model with its normal (tool z = -n, x along the azimuth, as a
// ring's), the laser is on over the arc only. Step mode: dwell fields at 0.9 w pitch along the arc.
// Within angular regions (robot/regions) an arc is cut at the region borders and each piece is
// cleaned in its region. In each region the arcs follow its last cleaning target, in order of height
// then azimuth, each reached by: lift (a retract) along the tool axis by approach_mm, a laser-off
// transit at that standoff over the model (waypoints <= max_step_mm and 4 deg of azimuth apart, as
// the rest of the path's samples), then down (an approach) along the tool axis; the region's
// retract follows the last arc. Touch-up targets have layer -1, slice -1 and
// `touch_up` set; they are judged by the safety gate and the reachability solver like any other.
// One call is one round; the pipeline runs up to plan.touch_up_rounds of them, each over what the
// last one missed, and drops a round that does not raise the coverage. Limits: arcs run at a single
// height (a spot on a steep, strongly curved stretch may need the arcs stacked, as above).
#include <string>
#include <vector>

#include "cleanpath/plan/plan.hpp"
#include "cleanpath/plan/surface_model.hpp"
#include "cleanpath/segment/layers.hpp"

namespace cleanpath {

/// An uncovered patch to touch up (part frame): azimuth [begin, end] (rad, end > begin, through 0
/// when end > 2 pi), height [z_min, z_max] (mm).
struct TouchUpSpot {
  double azimuth_begin = 0, azimuth_end = 0;
  double z_min = 0, z_max = 0;
  double area_mm2 = 0;
};

struct TouchUpResult {
  std::size_t spots = 0;   ///< spots touched up
  std::size_t arcs = 0;    ///< arcs (pieces within a region count one each)
  std::size_t targets = 0; ///< targets added
  double clean_length_mm = 0;  ///< laser-on length added (continuous mode)
  /// Bounded work (issue 26): spots that would need more than kTouchUpRingFactor x the rings their
  /// meridian extent needs at the line (ceil(extent / h) + 1) are not touched up (where the focus
  /// reach is tiny the pitch falls to 5 mm: a flat top's patch asked 67 turns a round); they stay
  /// uncovered, for the coverage gate to judge and name. A long thin band (a rim strip all round)
  /// needs one ring, however long.
  std::size_t skipped_spots = 0;
  double skipped_area_mm2 = 0, skipped_length_mm = 0;
};
inline constexpr double kTouchUpRingFactor = 4.0;

/// Adds the touch-up pass for `spots` to `plan` (file comment): `params` as for plan_path (focal
/// distance, speeds, approach, step sizes, process mode, unscanned policy); `meridian` the model's
/// meridian (job/pipeline.hpp model_profile) and `segment` the parameters whose focus reach sizes the
/// arcs; `regions` as for plan_path (empty: one region). Updates the plan's metrics. Deterministic.
/// Throws Error when the model is missing (params.model).
TouchUpResult add_touch_up(Plan& plan, const std::vector<TouchUpSpot>& spots, const PlanParams& params,
                           const Profile& meridian, const SegmentParams& segment,
                           const std::vector<AzimuthRange>& regions = {});

}  // namespace cleanpath
