// The part's surface model: a fitted surface of revolution with the measured local deviation, and
// the scan's support map. See plan/surface_model.hpp.
#include "cleanpath/plan/surface_model.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include <limits>

#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;
const double kSqrt2 = std::sqrt(2.0);

/// Catmull-Rom weights of knots k-1 .. k+2 at local parameter s in [0, 1], and their s-derivatives.
void catmull_rom(double s, double w[4], double dw[4]) {
  const double s2 = s * s, s3 = s2 * s;
  w[0] = 0.5 * (-s + 2 * s2 - s3);
  w[1] = 0.5 * (2 - 5 * s2 + 3 * s3);
  w[2] = 0.5 * (s + 4 * s2 - 3 * s3);
  w[3] = 0.5 * (-s2 + s3);
  dw[0] = 0.5 * (-1 + 4 * s - 3 * s2);
  dw[1] = 0.5 * (-10 * s + 9 * s2);
  dw[2] = 0.5 * (1 + 8 * s - 9 * s2);
  dw[3] = 0.5 * (-2 * s + 3 * s2);
}

/// The knot weights of f(t) over K knots t0 + k h: index of knot k-1 and four weights on real knots
/// (ghost knots beyond the ends are linear extrapolations: f_-1 = 2 f_0 - f_1, f_K = 2 f_K-1 - f_K-2).
struct Basis {
  int k0 = 0;         // first of 4 consecutive knots the weights apply to (after ghost folding)
  double w[4]{}, dw[4]{};
};
Basis basis(double t, double t0, double h, int K) {
  Basis b;
  double x = (t - t0) / h;
  int k = static_cast<int>(std::floor(x));
  k = std::clamp(k, 0, K - 2);
  const double s = x - k;  // may fall outside [0, 1] beyond the ends: cubic extrapolation of the end span
  double w[4], dw[4];
  catmull_rom(s, w, dw);
  // Knots k-1 .. k+2 onto real knots, folding ghosts.
  double cw[6] = {0, 0, 0, 0, 0, 0}, cdw[6] = {0, 0, 0, 0, 0, 0};  // knots k-1 .. k+4 window, start k-1
  auto add = [&](int knot, double a, double da) {
    const int slot = knot - (k - 1);
    cw[slot] += a;
    cdw[slot] += da;
  };
  for (int m = 0; m < 4; ++m) {
    const int knot = k - 1 + m;
    if (knot < 0) {
      add(0, 2 * w[m], 2 * dw[m]);
      add(1, -w[m], -dw[m]);
    } else if (knot > K - 1) {
      add(K - 1, 2 * w[m], 2 * dw[m]);
      add(K - 2, -w[m], -dw[m]);
    } else {
      add(knot, w[m], dw[m]);
    }
  }
  // The used knots lie within [max(0, k-1), min(K-1, k+2)]: a window of 4 starting at max(0, k-1)
  // (K >= 4 is guaranteed by the caller).
  b.k0 = std::clamp(k - 1, 0, K - 4);
  for (int m = 0; m < 4; ++m) {
    const int slot = b.k0 + m - (k - 1);
    b.w[m] = (slot >= 0 && slot < 6) ? cw[slot] : 0.0;
    b.dw[m] = (slot >= 0 && slot < 6) ? cdw[slot] / h : 0.0;
  }
  return b;
}

double robust_sigma(std::vector<double> r) {
  if (r.empty()) return 0;
  for (double& x : r) x = std::fabs(x);
  const auto mid = r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2);
  std::nth_element(r.begin(), mid, r.end());
  return 1.4826 * *mid;
}

/// One deviation row (cells evenly round the axis, centred at (c + 1/2) 2 pi / m) at azimuth theta:
/// linear between the two nearest cell centres, wrapping round.
double ring_value(const std::vector<double>& d, double theta) {
  const int m = static_cast<int>(d.size());
  if (m == 1) return d[0];
  const double x = theta / kTwoPi * m - 0.5;
  const double fl = std::floor(x);
  const double b = x - fl;
  const int i0 = ((static_cast<int>(fl) % m) + m) % m, i1 = (i0 + 1) % m;
  return (1 - b) * d[static_cast<std::size_t>(i0)] + b * d[static_cast<std::size_t>(i1)];
}

/// Fewest points whose median a deviation cell takes (fewer: filled from its neighbours).
std::size_t kMinCellPoints = 12;

double median(std::vector<double>& v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

SurfaceModel::SurfaceModel(const PointCloud& cloud, const NeighbourIndex& index, const SurfaceModelParams& prm)
    : index_(index) {
  const std::size_t n = cloud.size();
  if (n < 20) fail("the surface model needs at least 20 points");
  if (!(prm.bridge_gap_mm >= 0) || !std::isfinite(prm.bridge_gap_mm))
    fail(fmt::format("plan.bridge_gap_mm = {} is out of range: must be >= 0", prm.bridge_gap_mm));
  spacing_ = std::max(median_nn_spacing(cloud, index, 4000), 1e-3);
  gap_mm_ = std::max(0.5 * prm.bridge_gap_mm, 3 * spacing_);
  h_ = prm.profile_step_mm > 0 ? prm.profile_step_mm : std::clamp(2 * spacing_, 3.0, 10.0);

  // Meridian coordinates of every point.
  std::vector<double> tt(n), uu(n), th(n);
  double tmin = 1e300, tmax = -1e300;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = cloud.positions[i].cast<double>();
    const double rho = std::hypot(p.x(), p.y());
    tt[i] = (p.z() - rho) / kSqrt2;
    uu[i] = (p.z() + rho) / kSqrt2;
    double a = std::atan2(p.y(), p.x());
    if (a < 0) a += kTwoPi;
    th[i] = a;
    tmin = std::min(tmin, tt[i]);
    tmax = std::max(tmax, tt[i]);
  }
  if (!(tmax - tmin > 4 * h_)) fail("the surface model needs a part that spans some height along its axis");

  // The profile u = f(t): penalised least squares, then trimmed refits (file comment).
  t0_ = tmin;
  const int K = std::max(4, static_cast<int>(std::ceil((tmax - tmin) / h_)) + 1);
  std::vector<std::uint8_t> inlier(n, 1);
  std::vector<double> resid(n, 0.0);
  knots_.assign(static_cast<std::size_t>(K), 0.0);
  for (int pass = 0; pass < 3; ++pass) {
    // Per knot interval, the inliers' count: each interval's data weighs 1 in total.
    std::vector<double> count(static_cast<std::size_t>(K), 0.0);
    for (std::size_t i = 0; i < n; ++i)
      if (inlier[i]) count[static_cast<std::size_t>(std::clamp(static_cast<int>((tt[i] - t0_) / h_), 0, K - 1))] += 1;
    std::vector<double> ata(static_cast<std::size_t>(K) * 7, 0.0);  // band: ata[k * 7 + (j - k + 3)]
    std::vector<double> atb(static_cast<std::size_t>(K), 0.0);
    auto band = [&](int r, int c) -> double& { return ata[static_cast<std::size_t>(r) * 7 + static_cast<std::size_t>(c - r + 3)]; };
    for (std::size_t i = 0; i < n; ++i) {
      if (!inlier[i]) continue;
      const Basis b = basis(tt[i], t0_, h_, K);
      const double w = 1.0 / count[static_cast<std::size_t>(std::clamp(static_cast<int>((tt[i] - t0_) / h_), 0, K - 1))];
      for (int a = 0; a < 4; ++a) {
        atb[static_cast<std::size_t>(b.k0 + a)] += w * b.w[a] * uu[i];
        for (int c = 0; c < 4; ++c) band(b.k0 + a, b.k0 + c) += w * b.w[a] * b.w[c];
      }
    }
    const double lambda = 1.0;  // second differences: no bias on locally quadratic profiles
    for (int k = 1; k + 1 < K; ++k) {
      const int idx[3] = {k - 1, k, k + 1};
      const double c[3] = {1, -2, 1};
      for (int a = 0; a < 3; ++a)
        for (int b2 = 0; b2 < 3; ++b2) band(idx[a], idx[b2]) += lambda * c[a] * c[b2];
    }
    std::vector<Eigen::Triplet<double>> trip;
    for (int r = 0; r < K; ++r)
      for (int c = std::max(0, r - 3); c <= std::min(K - 1, r + 3); ++c)
        if (band(r, c) != 0) trip.emplace_back(r, c, band(r, c));
    Eigen::SparseMatrix<double> m(K, K);
    m.setFromTriplets(trip.begin(), trip.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(m);
    if (solver.info() != Eigen::Success) fail("the surface model's profile fit is singular");
    const Eigen::VectorXd x = solver.solve(Eigen::Map<const Eigen::VectorXd>(atb.data(), K));
    for (int k = 0; k < K; ++k) knots_[static_cast<std::size_t>(k)] = x(k);
    std::vector<double> r_in;
    for (std::size_t i = 0; i < n; ++i) {
      resid[i] = uu[i] - f(tt[i]);
      if (inlier[i]) r_in.push_back(resid[i]);
    }
    if (pass == 2) break;
    const double cut = std::max(3 * robust_sigma(r_in), 0.15);
    for (std::size_t i = 0; i < n; ++i) inlier[i] = std::fabs(resid[i]) <= cut;
  }
  t_lo_ = 1e300, t_hi_ = -1e300, base_z_ = 1e300;
  for (std::size_t i = 0; i < n; ++i)
    if (inlier[i]) {
      t_lo_ = std::min(t_lo_, tt[i]), t_hi_ = std::max(t_hi_, tt[i]);
      base_z_ = std::min(base_z_, static_cast<double>(cloud.positions[i].z()));
    }

  // A top the scan did not reach (e.g. an apex cap no station sees): the profile continues to the
  // axis along its end tangent, so the model closes the part and that cap counts as unscanned area.
  t_data_hi_ = t_hi_;
  {
    const double rho_hi = (f(t_hi_) - t_hi_) / kSqrt2;
    double rho_max = 0;
    for (double t = t_lo_; t <= t_hi_; t += h_) rho_max = std::max(rho_max, (f(t) - t) / kSqrt2);
    // Only a small cap (an apex): a scan that ends at a wide section (a cylinder, a part cut off
    // there) is open, and closing it would invent a lid.
    if (rho_hi > 2 * spacing_ && rho_hi < 0.35 * rho_max) {
      slope_hi_ = std::min(df(t_hi_), 0.5);
      t_hi_ += rho_hi * kSqrt2 / (1 - slope_hi_);
    }
  }

  // Deviation cells: rows in t, each split in azimuth by its circumference.
  const double cell = prm.cell_mm > 0 ? prm.cell_mm : std::clamp(8 * spacing_, 16.0, 40.0);
  row_dt_ = cell / 1.2;
  const int rows = std::max(1, static_cast<int>(std::ceil((t_hi_ - t_lo_) / row_dt_)));
  dev_.assign(static_cast<std::size_t>(rows), {});
  std::vector<std::vector<std::vector<double>>> bins(static_cast<std::size_t>(rows));
  for (int j = 0; j < rows; ++j) {
    const double tc = t_lo_ + (j + 0.5) * row_dt_;
    const double rho = std::max(0.0, (f(tc) - tc) / kSqrt2);
    const int cells = std::max(1, static_cast<int>(std::ceil(kTwoPi * rho / cell)));
    bins[static_cast<std::size_t>(j)].resize(static_cast<std::size_t>(cells));
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!inlier[i]) continue;
    const int j = std::clamp(static_cast<int>((tt[i] - t_lo_) / row_dt_), 0, rows - 1);
    auto& row = bins[static_cast<std::size_t>(j)];
    const int c = std::min(static_cast<int>(row.size()) - 1, static_cast<int>(th[i] / kTwoPi * static_cast<double>(row.size())));
    row[static_cast<std::size_t>(c)].push_back(resid[i]);
  }
  std::vector<std::vector<std::uint8_t>> known(static_cast<std::size_t>(rows));
  for (int j = 0; j < rows; ++j) {
    auto& row = bins[static_cast<std::size_t>(j)];
    auto& d = dev_[static_cast<std::size_t>(j)];
    auto& k = known[static_cast<std::size_t>(j)];
    d.assign(row.size(), 0.0);
    k.assign(row.size(), 0);
    for (std::size_t c = 0; c < row.size(); ++c)
      if (row[c].size() >= kMinCellPoints) d[c] = median(row[c]), k[c] = 1;
  }
  // Unknown cells: harmonic interpolation (Gauss-Seidel, fixed order: deterministic).
  for (int sweep = 0; sweep < 3000; ++sweep) {
    double change = 0;
    for (int j = 0; j < rows; ++j) {
      auto& d = dev_[static_cast<std::size_t>(j)];
      const int m = static_cast<int>(d.size());
      for (int c = 0; c < m; ++c) {
        if (known[static_cast<std::size_t>(j)][static_cast<std::size_t>(c)]) continue;
        const double theta = (c + 0.5) / m * kTwoPi;
        double s = 0;
        int cnt = 0;
        if (m > 1) s += d[static_cast<std::size_t>((c + m - 1) % m)] + d[static_cast<std::size_t>((c + 1) % m)], cnt += 2;
        if (j > 0) s += ring_value(dev_[static_cast<std::size_t>(j - 1)], theta), ++cnt;
        if (j + 1 < rows) s += ring_value(dev_[static_cast<std::size_t>(j + 1)], theta), ++cnt;
        if (cnt == 0) continue;
        const double v = s / cnt;
        change = std::max(change, std::fabs(v - d[static_cast<std::size_t>(c)]));
        d[static_cast<std::size_t>(c)] = v;
      }
    }
    if (change < 1e-4) break;
  }

  // Fit quality: distance of the inliers from the model surface (perpendicular in the meridian plane).
  double s2 = 0;
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!inlier[i]) continue;
    const double r = (uu[i] - g(th[i], tt[i])) / std::sqrt(1 + df(tt[i]) * df(tt[i]));
    s2 += r * r, ++m;
  }
  fit_rms_ = m ? std::sqrt(s2 / static_cast<double>(m)) : 0.0;
}

double SurfaceModel::f(double t) const {
  if (t > t_data_hi_ && t_hi_ > t_data_hi_) return f_data(t_data_hi_) + slope_hi_ * (t - t_data_hi_);
  return f_data(t);
}

double SurfaceModel::f_data(double t) const {
  const int K = static_cast<int>(knots_.size());
  const Basis b = basis(t, t0_, h_, K);
  double v = 0;
  for (int m = 0; m < 4; ++m) v += b.w[m] * knots_[static_cast<std::size_t>(b.k0 + m)];
  return v;
}

double SurfaceModel::df(double t) const {
  if (t > t_data_hi_ && t_hi_ > t_data_hi_) return slope_hi_;
  const int K = static_cast<int>(knots_.size());
  const Basis b = basis(t, t0_, h_, K);
  double v = 0;
  for (int m = 0; m < 4; ++m) v += b.dw[m] * knots_[static_cast<std::size_t>(b.k0 + m)];
  return v;
}

double SurfaceModel::e(double theta, double t) const {
  const int rows = static_cast<int>(dev_.size());
  const double y = std::clamp((t - t_lo_) / row_dt_ - 0.5, 0.0, static_cast<double>(rows - 1));
  const int j0 = std::min(static_cast<int>(y), rows - 1);
  const int j1 = std::min(j0 + 1, rows - 1);
  const double a = y - j0;
  return (1 - a) * ring_value(dev_[static_cast<std::size_t>(j0)], theta) +
         a * ring_value(dev_[static_cast<std::size_t>(j1)], theta);
}

Eigen::Vector3d SurfaceModel::point_at(double theta, double t) const {
  const double u = g(theta, t);
  const double rho = std::max(0.0, (u - t) / kSqrt2), z = (u + t) / kSqrt2;
  return {rho * std::cos(theta), rho * std::sin(theta), z};
}

Eigen::Vector3d SurfaceModel::normal_at(double theta, double t) const {
  // Meridian normal of the graph u = g(t) at this azimuth, (-g_t, 1) in (t, u), turned into (rho, z);
  // plus the azimuthal tilt the deviation's theta-slope gives (file comment).
  const double dt = 0.25 * h_;
  const double gt = df(t) + (e(theta, t + dt) - e(theta, t - dt)) / (2 * dt);
  const double nrm = std::sqrt(1 + gt * gt);
  const double nr = (1 + gt) / kSqrt2 / nrm, nz = (1 - gt) / kSqrt2 / nrm;
  const double u = g(theta, t);
  const double rho = (u - t) / kSqrt2;
  double nth = 0;
  if (rho > 1.0) {
    const double da = 1e-3;
    const double gth = (e(theta + da, t) - e(theta - da, t)) / (2 * da);
    nth = -gth / (nrm * rho);
  }
  const Eigen::Vector3d er(std::cos(theta), std::sin(theta), 0), et(-std::sin(theta), std::cos(theta), 0);
  return (nr * er + nz * Eigen::Vector3d::UnitZ() + nth * et).normalized();
}

double SurfaceModel::top_z() const {
  const double u = f(t_hi_);
  return (u + t_hi_) / kSqrt2;
}

double SurfaceModel::radius_at(double z) const {
  // rho(z): on the graph, z = (f(t) + t) / sqrt 2 grows with t; bisection.
  double lo = t_lo_, hi = t_hi_;
  auto zt = [&](double t) { return (f(t) + t) / kSqrt2; };
  if (z < zt(lo) || z > zt(hi)) return std::numeric_limits<double>::quiet_NaN();
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (zt(mid) < z ? lo : hi) = mid;
  }
  const double t = 0.5 * (lo + hi);
  return std::max(0.0, (f(t) - t) / kSqrt2);
}

SurfaceModel::Projection SurfaceModel::project(const Eigen::Vector3d& p) const {
  const double rho_p = std::hypot(p.x(), p.y());
  double theta = rho_p > 1e-9 ? std::atan2(p.y(), p.x()) : 0.0;
  if (theta < 0) theta += kTwoPi;
  const double tp = (p.z() - rho_p) / kSqrt2, up = (p.z() + rho_p) / kSqrt2;
  // Gauss-Newton on phi(t) = |(t, g(t)) - (tp, up)|^2 / 2, damped, within [t_lo, t_hi].
  auto phi = [&](double t) {
    const double a = t - tp, b = g(theta, t) - up;
    return a * a + b * b;
  };
  const double dt = 0.25 * h_;
  auto gslope = [&](double t) { return df(t) + (e(theta, t + dt) - e(theta, t - dt)) / (2 * dt); };
  double t = std::clamp(tp, t_lo_, t_hi_);
  double cur = phi(t);
  for (int it = 0; it < 40; ++it) {
    const double gt = gslope(t);
    const double grad = (t - tp) + (g(theta, t) - up) * gt;
    const double step = -grad / (1 + gt * gt);
    double lam = 1;
    bool moved = false;
    for (int ls = 0; ls < 12; ++ls, lam *= 0.5) {
      const double tn = std::clamp(t + lam * step, t_lo_, t_hi_);
      const double v = phi(tn);
      if (v <= cur) {
        moved = std::fabs(tn - t) > 1e-7;
        t = tn, cur = v;
        break;
      }
    }
    if (!moved) break;
  }
  Projection r;
  r.within = t > t_lo_ + 1e-6 && t < t_hi_ - 1e-6;
  r.point = point_at(theta, t);
  r.normal = normal_at(theta, t);
  const double dist = std::sqrt(cur);
  if (r.within) {
    const double gt = gslope(t);
    const double side = (-(tp - t) * gt + (up - g(theta, t)));  // along (-g_t, 1)
    r.signed_distance = side >= 0 ? dist : -dist;
  } else {
    r.signed_distance = inside(p) ? -dist : dist;
  }
  return r;
}

bool SurfaceModel::measured(const Projection& pr) const { return pr.within && measured(pr.point); }

bool SurfaceModel::measured(const Eigen::Vector3d& q) const {
  const auto near = [&](const NeighbourIndex& index) { return index.any_within(q, gap_mm_); };
  return near(index_) || (support_ && near(*support_));
}

SurfaceModel::~SurfaceModel() = default;

std::size_t SurfaceModel::add_support(const std::vector<Eigen::Vector3f>& points) {
  const double tol = std::max(2 * fit_rms_, 0.5);
  std::vector<std::uint8_t> keep(points.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 256), [&](const tbb::blocked_range<std::size_t>& rr) {
    for (std::size_t i = rr.begin(); i < rr.end(); ++i) {
      const Projection pr = project(points[i].cast<double>());
      keep[i] = pr.within && std::fabs(pr.signed_distance) <= tol ? 1 : 0;
    }
  });
  PointCloud on;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (keep[i]) on.positions.push_back(points[i]);
  support_.reset();
  if (!on.empty()) support_ = std::make_unique<NeighbourIndex>(on);
  return on.size();
}

bool SurfaceModel::inside(const Eigen::Vector3d& p) const {
  if (p.z() <= base_z_) return false;
  const double rho = std::hypot(p.x(), p.y());
  const double tp = (p.z() - rho) / kSqrt2, up = (p.z() + rho) / kSqrt2;
  if (tp < t_lo_ || tp > t_hi_) return false;
  double theta = rho > 1e-9 ? std::atan2(p.y(), p.x()) : 0.0;
  if (theta < 0) theta += kTwoPi;
  return up < g(theta, tp);
}

SurfaceSamples SurfaceModel::sample(double sp) const {
  if (!(sp > 0)) fail(fmt::format("surface sample spacing must be > 0, got {}", sp));
  // Arc length along the revolved profile, on a fine grid of t.
  const double dt = std::min(0.25 * h_, 0.5 * sp);
  const int steps = std::max(2, static_cast<int>(std::ceil((t_hi_ - t_lo_) / dt)));
  std::vector<double> ts(static_cast<std::size_t>(steps) + 1), arc(static_cast<std::size_t>(steps) + 1, 0.0);
  for (int k = 0; k <= steps; ++k) ts[static_cast<std::size_t>(k)] = t_lo_ + (t_hi_ - t_lo_) * k / steps;
  for (int k = 1; k <= steps; ++k) {
    const double tm = 0.5 * (ts[static_cast<std::size_t>(k)] + ts[static_cast<std::size_t>(k - 1)]);
    const double s = df(tm);
    arc[static_cast<std::size_t>(k)] = arc[static_cast<std::size_t>(k - 1)] +
                                        std::sqrt(1 + s * s) * (ts[static_cast<std::size_t>(k)] - ts[static_cast<std::size_t>(k - 1)]);
  }
  const double total_arc = arc.back();
  const int nrows = std::max(1, static_cast<int>(std::round(total_arc / sp)));
  const double ds = total_arc / nrows;
  std::vector<double> row_t(static_cast<std::size_t>(nrows)), row_rho(static_cast<std::size_t>(nrows));
  std::vector<std::size_t> offset(static_cast<std::size_t>(nrows) + 1, 0);
  for (int r = 0; r < nrows; ++r) {
    const double s = (r + 0.5) * ds;
    const auto it = std::lower_bound(arc.begin(), arc.end(), s);
    const std::size_t k = std::clamp<std::size_t>(static_cast<std::size_t>(it - arc.begin()), 1, arc.size() - 1);
    const double a = (s - arc[k - 1]) / std::max(arc[k] - arc[k - 1], 1e-12);
    const double t = ts[k - 1] + a * (ts[k] - ts[k - 1]);
    row_t[static_cast<std::size_t>(r)] = t;
    row_rho[static_cast<std::size_t>(r)] = std::max(0.0, (f(t) - t) / kSqrt2);
    const int cnt = std::max(1, static_cast<int>(std::round(kTwoPi * row_rho[static_cast<std::size_t>(r)] / sp)));
    offset[static_cast<std::size_t>(r) + 1] = offset[static_cast<std::size_t>(r)] + static_cast<std::size_t>(cnt);
  }
  SurfaceSamples out;
  const std::size_t total = offset.back();
  out.positions.resize(total);
  out.normals.resize(total);
  out.area_mm2.resize(total);
  out.measured.resize(total);
  tbb::parallel_for(tbb::blocked_range<int>(0, nrows, 4), [&](const tbb::blocked_range<int>& rr) {
    for (int r = rr.begin(); r < rr.end(); ++r) {
      const std::size_t o = offset[static_cast<std::size_t>(r)];
      const std::size_t cnt = offset[static_cast<std::size_t>(r) + 1] - o;
      const double t = row_t[static_cast<std::size_t>(r)];
      const double area = ds * kTwoPi * row_rho[static_cast<std::size_t>(r)] / static_cast<double>(cnt);
      for (std::size_t i = 0; i < cnt; ++i) {
        const double theta = (static_cast<double>(i) + 0.5 * (r % 2)) / static_cast<double>(cnt) * kTwoPi;
        const Eigen::Vector3d p = point_at(theta, t);
        out.positions[o + i] = p.cast<float>();
        out.normals[o + i] = normal_at(theta, t).cast<float>();
        out.area_mm2[o + i] = static_cast<float>(area);
        out.measured[o + i] = measured(p) ? 1 : 0;
      }
    }
  });
  for (std::size_t i = 0; i < total; ++i) {
    out.total_area_mm2 += out.area_mm2[i];
    if (out.measured[i]) out.measured_area_mm2 += out.area_mm2[i];
  }
  return out;
}

}  // namespace cleanpath
