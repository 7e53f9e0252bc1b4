#pragma once
// The base rim (issue 26, beyond the paper): where the skin ends, found from the skin alone, in the
// part frame (align/frame.hpp, after align()). The paper's radome stands on its base and its Z
// correction (2.1.3) only orients the axis; align() puts z = 0 at the median height of the lowest
// point per azimuth sector, and the surface model starts at the lowest point it keeps. A few
// outliers or flying pixels below the rim, a fixture ring, a table or a stand then extend the
// model downwards: in a 100 k point demo scan five flying pixels 3-10 mm below the rim and 7-12 mm
// outside the wall bent the model's normal there by 26 deg, so the lowest rings were planned on a
// surface that is not there (25 mm standoff error against the truth, "all targets pass").
//
// Method. Height bins of b mm (b from the point density near the base: about 4 points per azimuth
// sector per bin, 0.5 <= b <= 4 mm), each with its point count, the azimuth sectors (36) it
// fills, the median distance from the axis and its interquartile spread. Starting at the median height
// (the skin: at least half the points of any scan whose fixture is smaller than the part) the
// walk goes down bin by bin while the bin continues the skin: it fills at least half the sectors
// and holds at least 30 % of the points of the bins above it (median of the last 8 kept), its
// median radius is within max(2 mm, 1 % of the radius, 4 noise sigma) of the line through the last
// 8 kept bins, and its radii's interquartile spread is under 3 x (+ 3 mm) theirs (a horizontal face, a table or a
// stand's plate spreads its radii far wider). It stops at the first two bins in a row that do
// not: the end of the skin (nothing below), a step out to a fixture ring (a radius jump), a
// horizontal face. The rim height is then the median, over the sectors, of where each sector's skin
// ends: from the last kept bin down its points on the wall (within the radius tolerance) while each
// next one lies within 2 bins of the one above (the outlier removal thins the skin towards its
// edge, which the bins' counts take for its end; a flying pixel under the rim is farther). The
// median is robust to a few outliers in some sectors. The rim plane's tilt is fitted to those per
// sector heights (z = a + b cos phi + c sin phi) and reported.
//
// Everything more than `below_mm` (default: 1 mm + 3 noise sigma, at least half a bin) below the
// rim is not the part: outliers under the rim, a fixture ring, a post, a table; and so is what lies
// off the wall in the rim band (by more than max(1 mm, 4 noise sigma)), or beside the part beyond the 45 deg cone up from the rim (r - z
// more than the rim's radius, where the surface model's meridian graph has no part and outliers
// would be the lowest knots of its profile). It is removed, counted and reported (the stand). Limits: the base must be a rim across the axis (a planar or
// near-planar cut; a part cut away at a slant loses the part below the rim's lowest sector
// envelope only by the tilt); a skin hole across all azimuths (a band the scanner did not see)
// ends the walk there: the part below it is then taken for a stand and its removal is reported
// (and refused by the pipeline's removed-area check when large). Deterministic (serial).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cleanpath/align/frame.hpp"
#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath {

struct BaseParams {
  double below_mm = 0;  ///< points more than this below the rim are not the part (0: automatic, see file comment)
  /// Two sheets (the outer-skin step, before it separates them): each sector's outermost radius is
  /// its wall radius and the spread the whole bin's, and a bin is a face only when its radii spread
  /// wider than min_face_spread_mm too (the wall between the sheets).
  bool outer_envelope = false;
  double min_face_spread_mm = 0;
};

struct BaseFit {
  bool found = false;          ///< a rim was found (false: too few points; nothing removed, rim_z 0)
  double rim_z = 0;            ///< the rim height in the input (part) frame, mm
  double rim_radius_mm = 0;    ///< the wall's median radius at the rim
  double tilt_deg = 0;         ///< the rim plane's tilt against the plane across the axis
  double noise_mm = 0;         ///< the wall's radial noise sigma near the rim (robust)
  double bin_mm = 0;           ///< the height bin of the walk
  double below_mm = 0;         ///< the cut: points below rim_z - below_mm were removed
  int sectors = 0;             ///< azimuth sectors holding skin points at the rim
  double band_top_z = 0;       ///< the rim band's top (input frame): below it a point off the wall is not the skin
  std::vector<std::uint8_t> keep;  ///< per input point: 1 the part, 0 below the rim
  std::size_t removed = 0;     ///< the cloud's points below the rim or off the wall (the stand: outliers, fixture, table); extra points are marked in keep, not counted here
  std::size_t restored = 0;    ///< the pipeline's: points the outlier removal dropped on the wall at the rim, taken back
  double removed_depth_mm = 0; ///< how far below the rim the lowest removed point (of the cloud) lies
  double removed_max_radius_mm = 0;  ///< the largest distance from the axis among the removed points (of the cloud)
  /// What stopped the walk: "the skin ends", "a step out to a wider surface (a fixture ring?)",
  /// "a horizontal face (a table, a plate?)", "the lowest point".
  std::string stop;
  /// One line for the console: "base: rim at ... (N points below it removed: ...)".
  std::string summary() const;
};

/// Finds the rim of a part-frame cloud (see the file comment). `extra` points (e.g. those the
/// outlier removal dropped, part frame) do not take part in the walk (a hollow shell's dropped
/// points hold its inner skin, which the outer-skin step never saw) but in the rim's descent per
/// sector: the outlier removal thins the skin towards its edge, in a clean 120 k point scan the
/// bottom 6 mm of the wall all but gone. keep covers the cloud's points, then extra's. Throws
/// Error for a negative below_mm.
BaseFit fit_base(const PointCloud& part_cloud, const BaseParams& params = {},
                 const std::vector<Eigen::Vector3f>& extra = {});
/// The same on meridian coordinates: height z along the axis, distance r from it, azimuth phi
/// (radians, [-pi, pi]), one entry per point; only the first n_walk take part in the walk.
BaseFit fit_base(const std::vector<double>& z, const std::vector<double>& r, const std::vector<double>& phi,
                 const BaseParams& params = {}, std::size_t n_walk = static_cast<std::size_t>(-1));

/// The frame whose origin is on the rim: scan_to_part followed by a shift of -rim_z along z
/// (origin_scan moved up the axis by rim_z, height_mm less rim_z).
void move_origin_to_rim(Frame& frame, const BaseFit& base);

}  // namespace cleanpath
