#include "cleanpath/plan/cleaning_points.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "cleanpath/core/error.hpp"
#include "cleanpath/plan/normals.hpp"

namespace cleanpath {
namespace {

/// Robust residual threshold: 3 robust sigmas (1.4826 MAD), at least 0.05 mm.
double trim_threshold(std::vector<double> r) {
  for (double& x : r) x = std::fabs(x);
  const auto mid = r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2);
  std::nth_element(r.begin(), mid, r.end());
  return std::max(3 * 1.4826 * *mid, 0.05);
}

/// fit_plane with the points farther than trim_threshold from the first fit dropped (outliers that
/// survived preprocessing, e.g. flying pixels beside the surface, would tilt it), refitted once.
LocalPlane robust_plane_of(const PointCloud& cloud, const std::vector<Neighbour>& nb) {
  LocalPlane f = fit_plane(cloud, nb);
  std::vector<double> res;
  for (const auto& n : nb) res.push_back((cloud.positions[n.index].cast<double>() - f.centroid).dot(f.normal));
  const double t = trim_threshold(res);
  std::vector<Neighbour> keep;
  for (std::size_t i = 0; i < nb.size(); ++i)
    if (std::fabs(res[i]) <= t) keep.push_back(nb[i]);
  if (keep.size() >= 3 && keep.size() < nb.size()) f = fit_plane(cloud, keep);
  return f;
}

}  // namespace

SurfaceProbe::SurfaceProbe(const PointCloud& cloud, const NeighbourIndex& index, const CleaningPointParams& params)
    : cloud_(cloud), index_(index), params_(params) {
  if (cloud.size() < 6) fail("cleaning points need at least 6 surface points");
  spacing_ = std::max(median_nn_spacing(cloud, index, 4000), 1e-6);
  axial_radius_ = axial_radius(cloud);
}

std::vector<Neighbour> SurfaceProbe::neighbourhood(const Eigen::Vector3d& q, std::size_t k) const {
  std::vector<Neighbour> nb = index_.knn(q, std::max<std::size_t>(k, 6));
  // In a scan gap (hole, missing patch) the k nearest points all lie on one edge of it, and a fit to
  // them describes the edge, not the surface at q: grow the neighbourhood until it surrounds q.
  const double d0 = std::sqrt(nb.front().dist2);
  if (d0 > 2 * spacing_) {
    std::vector<Neighbour> wide = index_.radius(q, 2 * d0 + 3 * spacing_);
    if (wide.size() > nb.size()) nb = std::move(wide);
  }
  return nb;
}

SurfaceProbe::Result SurfaceProbe::probe(const Eigen::Vector3d& c, bool project) const {
  Result r;
  r.point = c;
  bool in_gap = false;
  Eigen::Vector3d quadric_normal = Eigen::Vector3d::Zero();
  if (project) {
    // Quadric height field h(u, v) over the tangent plane of the neighbourhood, evaluated at c;
    // fitted twice, the second time without the points beyond trim_threshold of the first fit.
    std::vector<Neighbour> nb = neighbourhood(c, params_.project_k);
    in_gap = std::sqrt(index_.knn(c, 1).front().dist2) > 2 * spacing_;
    const LocalPlane plane = robust_plane_of(cloud_, nb);
    const Eigen::Vector3d n = plane.normal;
    const Eigen::Vector3d e1 = n.unitOrthogonal();
    const Eigen::Vector3d e2 = n.cross(e1);
    double scale = 0;
    for (const auto& q : nb) scale = std::max(scale, std::sqrt(q.dist2));
    scale = std::max(scale, 1e-6);
    Eigen::MatrixXd a(static_cast<Eigen::Index>(nb.size()), 6);
    Eigen::VectorXd b(static_cast<Eigen::Index>(nb.size()));
    for (std::size_t i = 0; i < nb.size(); ++i) {
      const Eigen::Vector3d d = cloud_.positions[nb[i].index].cast<double>() - plane.centroid;
      const double u = d.dot(e1) / scale, v = d.dot(e2) / scale;
      const auto row = static_cast<Eigen::Index>(i);
      a.row(row) << u * u, u * v, v * v, u, v, 1.0;
      b(row) = d.dot(n);
    }
    const Eigen::Vector3d dc = c - plane.centroid;
    const double u = dc.dot(e1) / scale, v = dc.dot(e2) / scale;
    double h = 0, hu = 0, hv = 0;  // ill-conditioned quadric: the plane through the neighbours' centroid
    for (int pass = 0; pass < 2; ++pass) {
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
      const auto& sv = svd.singularValues();
      if (a.rows() < 6 || !(sv(5) > 1e-6 * sv(0))) break;
      const Eigen::VectorXd x = svd.solve(b);
      h = x(0) * u * u + x(1) * u * v + x(2) * v * v + x(3) * u + x(4) * v + x(5);
      hu = (2 * x(0) * u + x(1) * v + x(3)) / scale;
      hv = (x(1) * u + 2 * x(2) * v + x(4)) / scale;
      if (pass == 1) break;
      const Eigen::VectorXd res = a * x - b;
      const double t = trim_threshold(std::vector<double>(res.data(), res.data() + res.size()));
      std::vector<Eigen::Index> keep;
      for (Eigen::Index i = 0; i < res.size(); ++i)
        if (std::fabs(res(i)) <= t) keep.push_back(i);
      if (keep.size() == static_cast<std::size_t>(res.size()) || keep.size() < 12) break;
      Eigen::MatrixXd a2(static_cast<Eigen::Index>(keep.size()), 6);
      Eigen::VectorXd b2(static_cast<Eigen::Index>(keep.size()));
      for (std::size_t i = 0; i < keep.size(); ++i) {
        a2.row(static_cast<Eigen::Index>(i)) = a.row(keep[i]);
        b2(static_cast<Eigen::Index>(i)) = b(keep[i]);
      }
      a = std::move(a2);
      b = std::move(b2);
    }
    r.point = plane.centroid + dc.dot(e1) * e1 + dc.dot(e2) * e2 + h * n;
    quadric_normal = (n - hu * e1 - hv * e2).normalized();
  }
  if (project && (in_gap || params_.normal_method == NormalMethod::quadric)) {
    // The quadric's normal at the projected point (the default, see cleaning_points.hpp); in a scan
    // gap always, where the neighbourhood is one-sided or a ring and its plane is tilted.
    r.normal = orient_outward(r.point, quadric_normal, axial_radius_);
    r.variation = 0;
    r.in_gap = in_gap;
    return r;
  }
  const LocalPlane f = robust_plane_of(cloud_, neighbourhood(r.point, params_.normal_k));  // eqs. 14-16
  r.normal = orient_outward(r.point, f.normal, axial_radius_);                      // eq. 17
  r.variation = f.variation();
  return r;
}

std::vector<CleaningPoint> cleaning_points(const PointCloud& cloud, const NeighbourIndex& index,
                                           const Slices& slices, const CleaningPointParams& params) {
  const SurfaceProbe probe(cloud, index, params);
  std::vector<CleaningPoint> out;
  out.reserve(slices.slices.size());
  for (const Slice& s : slices.slices) {
    CleaningPoint cp;
    cp.slice = s.id;
    cp.layer = s.layer;
    cp.sector = s.sector;
    cp.area_mm2 = s.area_mm2;
    cp.centroid = s.centroid;  // eq. 13
    const SurfaceProbe::Result r = probe.probe(s.centroid, params.project_to_surface);
    cp.point = r.point;
    cp.normal = r.normal;
    cp.variation = r.variation;
    cp.correction_mm = (cp.point - cp.centroid).dot(cp.normal);
    double az = std::atan2(cp.point.y(), cp.point.x());
    if (az < 0) az += 2 * std::numbers::pi;
    cp.azimuth = az;
    out.push_back(cp);
  }
  return out;
}

}  // namespace cleanpath
