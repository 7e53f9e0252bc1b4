// PCA of a point set, paper eqs. 5-7.
#include <Eigen/Eigenvalues>

#include "revolution.hpp"

namespace cleanpath::align_detail {

Pca compute_pca(const std::vector<Eigen::Vector3d>& points) {
  Pca p;
  const std::size_t n = points.size();
  if (n == 0) return p;
  // Eq. 5: centroid. Two passes (mean, then centred sums) keep the covariance accurate for scans
  // far from their origin. Serial sums in point order: same bits for any thread count.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& q : points) sum += q;
  p.centroid = sum / static_cast<double>(n);
  // Eq. 6: covariance C_P = 1/N sum (P_i - Q̄)(P_i - Q̄)^T.
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (const auto& q : points) {
    const Eigen::Vector3d d = q - p.centroid;
    c.noalias() += d * d.transpose();
  }
  c /= static_cast<double>(n);
  // Eq. 7: C_P = U D U^T. Eigen returns ascending eigenvalues; we store descending.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(c);
  for (int k = 0; k < 3; ++k) {
    p.eigenvalues[k] = std::max(0.0, es.eigenvalues()[2 - k]);
    Eigen::Vector3d v = es.eigenvectors().col(2 - k).normalized();
    Eigen::Index big = 0;
    v.cwiseAbs().maxCoeff(&big);
    if (v[big] < 0) v = -v;
    p.vectors.col(k) = v;
  }
  return p;
}

}  // namespace cleanpath::align_detail
