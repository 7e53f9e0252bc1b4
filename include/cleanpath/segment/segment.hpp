#pragma once
// Segmentation (paper 2.2): the aligned radome cloud is cut into height layers and each layer
// into angular sectors; a (layer, sector) cell is a slice, one patch of surface that the laser
// cleans from one cleaning point. The result is the paper's slice database S = {s1 ... si}.
//
// Input frame: the PART frame of align/frame.hpp (+z the symmetry axis from base to apex, the
// axis through x = y = 0, azimuth zero along +x). Units: mm, radians.
//
// Layering (paper 2.2.1, "Slicing in the Z-axis direction"):
//  - Layering::paper: layer height dh = p * cos(theta) with p = h * (1 - overlap); G = ceil(H / dh)
//    layers from the lowest to the highest point, points assigned by z.
//  - Layering::focus (default, beyond the paper; segment/layers.hpp focus_layers): each layer's
//    ring is placed where the galvo line, centred on it, reaches the previous ring's reach less a
//    seam margin while staying in focus and within the incidence limit along the measured
//    meridian; the pitch follows the meridian's curvature, and rings shrink towards the apex until
//    one reaches the tip.
//  - Layering::adaptive (beyond the paper): the meridian profile r(z) is measured from the
//    cloud (segment/layers.hpp) and the boundaries are placed at equal slant height (arc length
//    along the meridian) p' = S / ceil(S / p) <= p, where S is the meridian length from the base
//    to the apex. Equal bands (rather than bands of exactly p plus a sliver at the apex) keep every
//    band within the cleaning range and leave no thin leftover layer. The apex cap is the last
//    layer: a disc of meridian radius p' around the apex.
// Sectors (paper 2.2.1, "Projection-based point cloud segmentation", Figs. 6-7): per layer the
// points are projected onto XY into an image of `pixel_mm` pixels, binarised, closed
// (morphology), and the ring's outer contour gives the circumference W; n = ceil(W / w') sectors
// with w' = w * (1 - overlap), alpha = 2 pi / n, sector k covering azimuth [k alpha, (k+1) alpha).
// Points are labelled through the label image (Labelling::projection, the paper's method) or
// directly by atan2 about the axis (Labelling::polar). See segment/projection.hpp.
// The cap layer is sectored like any band from its rim circumference: one slice when the rim is
// at most w' round (a pointed nose), otherwise n wedges meeting at the apex, each with a rim arc
// <= w' and a meridian length p' <= h, i.e. the same patch size as every other slice.
// Overlap shrinks both the band pitch (h) and the sector arc (w), so neighbouring cleaning
// patches of the full h x w share that fraction.
// Slices with fewer than min_points points are merged with an adjacent sector of the same layer
// (the nearer one across any empty sectors, then the one with fewer points, then the preceding
// one) until all are large enough; a layer left with a single small slice joins the slice at its
// azimuth in the nearest layer below (else above). Sectors without points (scan gaps) are not
// slices. Every merge and gap is reported in Slices::merged_notes.
//
// Deterministic: the same cloud and params give the same Slices whatever the thread count.

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <limits>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath {

struct Profile;  // segment/layers.hpp

enum class Layering { paper, adaptive, focus };
enum class Labelling { projection, polar };

/// "paper" | "adaptive"; throws Error naming the key segment.layering otherwise.
Layering parse_layering(const std::string& name);
std::string layering_name(Layering l);
/// "projection" | "polar"; throws Error naming the key segment.labelling otherwise.
Labelling parse_labelling(const std::string& name);
std::string labelling_name(Labelling l);

struct SegmentParams {
  Layering layering = Layering::focus;
  double h_mm = 100.0;  ///< laser cleaning range along the meridian (band slant height)
  double theta_rad = 36.87 * 3.14159265358979323846 / 180.0;  ///< paper mode only: the paper's experiment
  double overlap = 0.0;  ///< 0 <= overlap < 1: fraction of h and w shared by neighbours
  /// Projection image pixel (mm). The image method mislabels points in a strip about pixel/4 wide
  /// along every sector border (about 0.3 * pixel / w of the points: 0.07 % at 0.25 mm and
  /// w = 100 mm); 0.25 mm keeps it below 0.1 %. Images are limited to 8192 pixels a side (the
  /// pixel grows, with a warning, for a larger part).
  double pixel_mm = 0.25;
  double w_mm = 100.0;  ///< horizontal (circumferential) cleaning range
  int min_points = 30;  ///< fewer points than this cannot carry a plane fit: merged
  Labelling labelling = Labelling::projection;
  /// Focus layering (layers.hpp focus_layers): the laser's depth of focus (+-, laser.focal_depth_mm),
  /// incidence limit (laser.max_incidence_deg) and the margin by which neighbouring bands overlap.
  double focal_depth_mm = 2.0;
  double max_incidence_rad = 10 * 3.14159265358979323846 / 180.0;
  double seam_mm = 3.0;
  /// Focus layering: the meridian the reach is computed on, when the caller has a better one than
  /// the profile measured from the cloud (the pipeline passes its surface model's, the surface the
  /// tool is oriented by: at a rim's flare the measured profile's kink and the model disagree).
  /// Not owned; null: the measured profile.
  const Profile* meridian = nullptr;
};

/// Throws Error (message naming the segment.* key and the value) when a parameter is out of range:
/// h <= 0, theta outside [0, 90 deg), overlap outside [0, 1), pixel <= 0, w <= 0, min_points < 1,
/// or any non-finite value.
void validate(const SegmentParams& params);

struct Layer {
  int index = 0;
  double z_min = 0, z_max = 0;  ///< height range (mm); points with z_min <= z < z_max (first/last open)
  double circumference_mm = 0;  ///< W: from the ring's outer contour (see projection.hpp)
  int sectors = 0;              ///< n = ceil(W / w')
  double slant_mm = 0;          ///< meridian arc length of the band, from the measured profile
  /// Focus layering: the height of the layer's ring (its cleaning points are placed on the surface
  /// at this height, where the layering computed the line's reach). NaN: at the slice centroids.
  double ring_z = std::numeric_limits<double>::quiet_NaN();
  double ring_r = 0;            ///< the profile radius at ring_z
  /// Focus layering: the meridian length the ring's line covers in focus and within the incidence
  /// limit (<= h; h where it is not what limits the reach); 0 for the other layerings.
  double band_mm = 0;
};

struct Slice {
  int id = 0;  ///< 0-based, consecutive, ordered by (layer, sector)
  int layer = 0;
  int sector = 0;                                      ///< first sector of the slice (0-based)
  std::vector<std::uint32_t> points;                   ///< indices into the input cloud, ascending
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< mean of the points (paper eq. 13)
  double area_mm2 = 0;                  ///< surface area of the patch from the measured profile
  double angle_min = 0, angle_max = 0;  ///< azimuth range (rad), 0 <= angle_min < 2 pi, angle_max > angle_min
                                        ///< (may exceed 2 pi when merged across 0)
};

struct Slices {
  std::vector<Layer> layers;
  std::vector<Slice> slices;
  std::vector<std::int32_t> point_slice;  ///< slice id of every input point (all >= 0)
  std::vector<std::string> merged_notes;  ///< one line per merge / empty sector
};

/// Segments a cloud in the part frame. Throws Error for bad params (validate), an empty cloud, or a
/// cloud that spans no volume (all points coincident, on a line or on a plane: no radome scan).
Slices segment(const PointCloud& part_cloud, const SegmentParams& params);

}  // namespace cleanpath
