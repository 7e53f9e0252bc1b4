#include "cleanpath/plan/head_clearance.hpp"

#include <algorithm>
#include <cmath>

namespace cleanpath {

double head_model_clearance(const SurfaceModel& model, const Eigen::Vector3d& front, const Eigen::Vector3d& back,
                            double length_mm, double radius_mm) {
  const double step = std::max(1.0, radius_mm);
  const int n = std::max(1, static_cast<int>(std::ceil(length_mm / step)));
  const Eigen::Vector3d end = front + back * length_mm;
  double worst = 1e300;
  for (int k = 0; k <= n; ++k) {
    const Eigen::Vector3d c = front + (end - front) * (double(k) / n);
    const SurfaceModel::Projection pr = model.project(c);
    const double d = (model.inside(c) ? -std::fabs(pr.signed_distance) : pr.signed_distance) - radius_mm;
    worst = std::min(worst, d);
  }
  return worst;
}

}  // namespace cleanpath
