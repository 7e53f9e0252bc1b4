#pragma once
// Projection-based angular segmentation of one layer (paper 2.2.1, Figs. 6-7), and the direct
// polar labelling it is checked against. Part frame: the axis is x = y = 0, azimuth zero along +x.
//
// The paper's method, step by step (project_ring):
//  1. project the layer's points onto XY and normalise them into an image of `pixel_mm` pixels
//     (the grid is anchored at the axis, so a pixel's centre angle is exact);
//  2. binarise: a pixel holding any point is 255;
//  3. close small gaps: morphological closing with a square of half-size `closing_mm` (closing
//     never clears a pixel, so every point still lands on a set pixel);
//  4. extract the contours (OpenCV findContours) and take the circumference W from the OUTER
//     contour: the outer edge of a band's projection is its widest circle, and sectors sized on it
//     have an arc <= w everywhere in the band, so each patch fits the cleaning range (the mean of
//     outer and inner would let the lower rim's arcs exceed w). W is the perimeter of the convex
//     hull of the outer contours (all contours of at least 2 % of the largest one's area, so a ring
//     broken by a scan gap still counts whole): for the circular sections of a radome the hull is
//     the circle, and unlike the raw pixel contour it is not lengthened by the staircase of pixels
//     or by notches that holes cut into the rim. When the points do not go all the way round the
//     axis (a scan from one side) the hull would be the hull of an arc, so W = 2 pi r_out instead
//     (r_out the largest distance of the contour from the axis);
//  5. n = ceil(W / w) sectors of angle alpha = 2 pi / n (sector k: azimuth [k alpha, (k+1) alpha));
//  6. the label image: every set pixel gets the sector of its centre's azimuth (+1; 0 = empty);
//  7. each point gets the label of its pixel.
// A point is labelled differently from its own azimuth only when its pixel centre lies across a
// sector border, i.e. within a pixel half-diagonal of it: a strip about pixel/4 wide on average,
// which is a fraction of about 0.3 * pixel / w of the points.
//
// Limits: images are at most kMaxImageSide pixels a side (for a larger layer the pixel grows and
// RingMeasure::pixel_mm says so); the closing half-size is at most kMaxClosingPx pixels. The work
// is bounded by the points too (issue 15): an image over kFreeImagePixels gets at most
// kMaxPixelsPerPoint pixels per point of the layer, the pixel growing to fit, so that a large part
// scanned sparsely (a 9 m radome at 12 mm spacing) does not cost 67 M pixels per layer. Neither
// limit binds at the default 0.25 mm pixel on a layer up to 1 m across (the sample radome's 900 mm).

#include <cstdint>
#include <span>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath {

inline constexpr int kMaxImageSide = 8192;
inline constexpr int kMaxClosingPx = 64;
inline constexpr double kFreeImagePixels = 4096.0 * 4096.0;
inline constexpr double kMaxPixelsPerPoint = 1024;
/// Most sectors a layer may have (segment() throws beyond).
inline constexpr int kMaxSectors = 65534;  // labels are 16-bit (0 = empty)

struct RingMeasure {
  double circumference_mm = 0;  ///< W
  bool closed = false;          ///< the points go all the way round the axis
  double outer_radius_mm = 0;   ///< largest distance of the outer contour from the axis
  double pixel_mm = 0;          ///< pixel actually used
  int closing_px = 0;           ///< closing half-size actually used (pixels)
  int width = 0, height = 0;    ///< image size (pixels)
};

struct RingLabels {
  RingMeasure ring;
  int sectors = 0;          ///< n (0 when there are no points)
  std::vector<int> sector;  ///< per index given, 0 <= sector < n (empty unless labels were asked for)
};

/// The sector of an azimuth (radians, any value): floor(mod(a, 2 pi) / (2 pi / n)), in [0, n).
int sector_of_angle(double azimuth_rad, int n);

/// Steps 1-7 above for the points `indices` of `cloud`; `sector_width_mm` is w (n = ceil(W / w),
/// at least 1). With label_points false, steps 6-7 are skipped. Throws Error when n would exceed
/// kMaxSectors. No points: all zero.
RingLabels project_ring(const PointCloud& cloud, std::span<const std::uint32_t> indices, double pixel_mm,
                        double closing_mm, double sector_width_mm, bool label_points);

/// Direct polar labelling: sector_of_angle(atan2(y, x), n) for each point.
std::vector<int> label_polar(const PointCloud& cloud, std::span<const std::uint32_t> indices, int n);

}  // namespace cleanpath
