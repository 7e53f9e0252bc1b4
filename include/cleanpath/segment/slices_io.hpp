#pragma once
// The slice database on disk (paper 2.2.2, Fig. 8):
//  - slices.ply: the part-frame cloud, each point coloured by its slice;
//  - slices.csv: one row per slice (id, layer, sector, points, centroid, area, azimuth range);
//  - unfolded.png: the paper's Fig. 8b, the surface unrolled: azimuth 0..360 deg across, meridian
//    arc length from the base (bottom) to the apex (top) up; each slice's cell is drawn in a light
//    tint of its colour, its scanned points in the full colour (so scan gaps show as light areas),
//    slice borders in dark grey, axes labelled.
// Colours are stable and distinct: slice id k gets hue frac(k * 0.618034) (golden ratio), so
// neighbouring ids are far apart in hue; saturation and value alternate with the id.
// All files are written atomically (core/file.hpp).

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/cloud/point_cloud.hpp"
#include "cleanpath/segment/segment.hpp"

namespace cleanpath {

/// The colour of slice `id` (id >= 0).
Rgb slice_color(int id);

/// The CSV text: header `id,layer,sector,points,centroid_x,centroid_y,centroid_z,area_mm2,
/// angle_min_deg,angle_max_deg`, one row per slice, mm / mm² / degrees with 3 decimals.
std::string slices_csv(const Slices& slices);
void write_slices_csv(const std::filesystem::path& path, const Slices& slices);

/// The part cloud with every point coloured by its slice (normals kept, faces dropped).
PointCloud colored_by_slice(const PointCloud& part_cloud, const Slices& slices);
void write_slices_ply(const std::filesystem::path& path, const PointCloud& part_cloud, const Slices& slices,
                      const WriteOptions& options = {});

struct UnfoldedParams {
  int width_px = 1440;  ///< plot width (0.25 deg per pixel); the height follows the part's
                        ///< meridian length / base circumference, within [240, 1600] pixels
};
/// The unfolded map as PNG bytes. `part_cloud` and `slices` must belong together
/// (slices.point_slice.size() == part_cloud.size()); throws Error otherwise.
std::vector<std::uint8_t> unfolded_png(const PointCloud& part_cloud, const Slices& slices,
                                       const UnfoldedParams& params = {});
void write_unfolded_png(const std::filesystem::path& path, const PointCloud& part_cloud, const Slices& slices,
                        const UnfoldedParams& params = {});

}  // namespace cleanpath
