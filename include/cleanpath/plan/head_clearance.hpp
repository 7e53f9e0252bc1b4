#pragma once
// The laser head's body against the part's surface model: one query for the safety gate's
// per-target clearance (verify/validation.hpp) and the cell's joint moves (robot/regions.hpp).
#include <Eigen/Core>

#include "cleanpath/plan/surface_model.hpp"

namespace cleanpath {

/// The least distance (mm) of a cylinder of `radius_mm` around the segment from `front` (the tool
/// point) `length_mm` along the unit vector `back` (towards the flange) from the model's surface,
/// sampled every max(1, radius) mm along the segment: the signed distance of each sample (negative
/// inside the part) less the radius. Below -radius_mm the axis itself is inside the part.
double head_model_clearance(const SurfaceModel& model, const Eigen::Vector3d& front, const Eigen::Vector3d& back,
                            double length_mm, double radius_mm);

}  // namespace cleanpath
