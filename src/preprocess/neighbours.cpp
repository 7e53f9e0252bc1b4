// PLACEHOLDER: the preprocess helper replaces this with the one neighbour engine.
#include "cleanpath/preprocess/neighbours.hpp"
namespace cleanpath {
double median_nn_spacing(const PointCloud&, std::size_t) { return 0.0; }
}
