#pragma once
// The outer skin of a hollow shell (issue 17): from a scan that holds the inside and the rim face as
// well as the outside (a hand-held scan of a radome off the aircraft, a closed CAD solid with outer
// skin, inner skin and rim), keep the surface the laser sees from outside.
//
// It lives in align/ because it needs an axis: a first surface-of-revolution fit (align() with a
// relaxed revolution limit, so that two sheets a wall apart still fit, on <= 12 k strided points).
// A table the part stands on (the largest plane, holding >= 8 % of the points with the rest on one
// side) is left out of that first fit only (a table as large as the part pulled it 40 deg off).
// The base plane is found from the heights, not from the fit's lowest points (which a stand would
// be): where the skin ends walking down the wall from mid-height (align/base.hpp, each sector's
// outermost radius standing for it, so that two sheets are one wall; a fixture ring's step out, a
// table's face or the end of the points stops it), or, when that walk finds nothing, the lower edge
// of the lowest 20 mm run of 2 mm height bins that look like the wall (points in >= 80 % of the
// azimuth sectors the best bin fills, radii spread 10-90 % < max_wall_mm + 5 mm). Points more than
// 3 mm below it (with a second sheet: below the cut) are a stand, a table, a turntable: when they
// are >= 1 % of the points (and < half; more is never removed so, the plane would cut the part) they are removed, in auto even for a single sheet, and the
// first axis is fitted again without them. Then, in that frame, the meridian half plane of each azimuth sector seen in polar coordinates (rho, theta)
// from the axis point on the base plane: a convex radome profile is star-shaped from there, so
// along every ray the outer skin is the farthest sheet. Per (theta, azimuth) cell (theta bins of
// ~8 mm of arc, sectors of >= 24 points per cell on average) the second-farthest point is an
// envelope vertex; a point's offset d is its distance inward from the line through the envelope
// vertices of its cell and the neighbouring theta cell (a chord of the outer skin). The histogram of
// d (0.25 mm bins) has the outer sheet's peak at 0; a second sheet is a second peak (>= 10 % of the
// first, >= min_second_sheet of the points) beyond the valley where the first falls below 5 % of
// its height. The cut is the middle of the gap between the two peaks, which removes the inner skin,
// most of the rim face (what lies farther than the cut from the outer wall: a corner band about
// half a wall wide stays) and whatever lies inside the shell (a stand or fixture in the cavity).
// The wall thickness is the median offset of the second sheet's points.
//
// Limits: the profile must be star-shaped from the base centre (every convex radome, a dome, a
// cone; not a re-entrant shape); a hole in the outer skin wider than a theta cell lets the inner
// skin behind it stand for the outer skin there; sheets closer than ~2 mm + 6 noise sigma are one
// peak and are not separated (they then lie within the depth of focus of one another or fail the
// revolution fit); mesh normals are not used (CAD exports' winding is not reliable: the geometry
// decides). Deterministic: serial reductions in a fixed order.

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cleanpath/align/align.hpp"
#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath {

enum class OuterSkinMode { automatic, on, off };
/// "auto" | "on" | "off"; throws Error otherwise.
OuterSkinMode parse_outer_skin_mode(const std::string& name);
std::string outer_skin_mode_name(OuterSkinMode mode);

struct OuterSkinParams {
  OuterSkinMode mode = OuterSkinMode::automatic;  ///< auto: applied when a second sheet is found
  double max_wall_mm = 60.0;       ///< a second sheet is looked for up to this far inside the outer one
  double min_second_sheet = 0.03;  ///< auto: the second sheet must hold at least this share of the points
  double cell_mm = 8.0;            ///< theta cell, as arc length at the part's largest polar radius
};

struct OuterSkinResult {
  PointCloud cloud;                 ///< the kept points (input order; faces dropped when any is removed)
  bool applied = false;             ///< points were removed (mode on, or auto with a second sheet)
  bool second_sheet = false;        ///< a second sheet was found
  std::size_t points_in = 0;
  std::size_t removed_inside = 0;   ///< inner skin, rim face, anything inside the outer skin
  std::size_t removed_below = 0;    ///< below the base plane (stand, table)
  double removed_area_m2 = 0;       ///< estimate: removed points at the outer skin's point density
  /// The points removed below the base plane (input frame), for the pipeline's check that they are
  /// not the part (job/pipeline.hpp check_removals); more than half the points are never removed so.
  std::vector<Eigen::Vector3f> below_points;
  double wall_mm = 0;               ///< median offset of the second sheet (0 without one)
  double cut_mm = 0;                ///< the offset beyond which points were removed
  double seconds = 0;
  /// One line for the console and the log: "outer skin: removed ... (wall 12.1 mm)" or "single sheet".
  std::string summary() const;
};

/// Validates (max_wall_mm in (0, 1000], min_second_sheet in (0, 1), cell_mm in [1, 100]; Error naming
/// the parameter).
void validate(const OuterSkinParams& params);

/// The outer skin of `cloud` (mm). Mode off: the cloud unchanged. Otherwise a first axis by align()
/// with `align` (its revolution limit relaxed to 25 %); if that fails, auto returns the cloud
/// unchanged (align proper then reports the problem) and on rethrows.
OuterSkinResult extract_outer_skin(const PointCloud& cloud, const OuterSkinParams& params, const AlignParams& align = {});

}  // namespace cleanpath
