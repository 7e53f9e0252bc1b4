#pragma once
// PLACEHOLDER: the preprocess helper replaces this with the one neighbour engine.
#include <cstddef>
#include "cleanpath/cloud/point_cloud.hpp"
namespace cleanpath {
/// Median distance from a point to its nearest other point (mm), over up to `max_queries` points
/// chosen deterministically; 0 for fewer than 2 points.
double median_nn_spacing(const PointCloud& cloud, std::size_t max_queries = 100000);
}
