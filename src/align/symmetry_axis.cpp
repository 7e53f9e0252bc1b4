// The true symmetry axis: fitting a surface of revolution to the points (beyond the paper, which
// takes the least-variance PCA direction as the axis; see align.hpp).
//
// Model. For an axis (unit a through point p) every point has a height z = (x - p)·a and a radius
// r = |x - p - z a|. In the half plane (r, z) the points of a surface of revolution lie on one
// meridian curve. We describe that curve in polar coordinates about a centre on the axis at
// mid-height, after scaling heights by s = R / H (R the radius, H the height) so that squat and
// elongated radomes look alike: phi = atan2((z - zc) s, r), rho = hypot(r, (z - zc) s). Every convex
// radome profile (ogive, von Karman, ellipsoid, paraboloid, blunted cone, a dome) is star-shaped
// about that centre, so rho(phi) is a function; we model it as a linear spline on K knots with a
// small second-difference penalty (fills knots without data, e.g. holes). The residual of a point
// is rho - rho_hat(phi).
//
// Fit. Variable projection + Levenberg-Marquardt over 4 parameters (2 tilts of a, 2 shifts of p
// perpendicular to a): for every trial axis the spline is re-solved, so the cost is the spread of
// the points about the best profile for that axis. The Jacobian is by forward differences (the
// cost is continuous: hat-function weights, clamped ends). Huber weights (k = 3 robust sigma) are
// fixed per iteration. Scan-dependent constants (centre height, scale, knot range, rim points) are
// also fixed within one iteration and refreshed at the next, so each LM step compares like with
// like.
//
// Rim term. A sphere (the ellipsoid with length = radius) fits every axis through its centre; what
// fixes a radome's axis then is its open base: the rim is a circle in a plane perpendicular to the
// axis. Per 5 deg azimuth sector the lowest point (from the base side) is a rim sample; a robust
// plane fit drops sectors whose lowest point is not on the rim (occlusion, holes); the rim
// residual is the sample's height minus the mean rim height. With ~70 rim samples against tens of
// thousands of surface points this term only matters where the surface leaves the axis undecided.
// From one side the lowest point per sector is often an occlusion edge and the rim is dropped;
// align() then finds the rim by boundary points and circles (rim.cpp) and passes it in
// (RevolutionOptions::rim). RevolutionFit::axis_sigma_rad tells align() when the surface is flat
// over axis directions.

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "revolution.hpp"

namespace cleanpath::align_detail {
namespace {

constexpr int kAzimuthSectors = 72;
constexpr double kHuber = 3.0;
/// evaluate() works in blocks of this many points (its sums are per block, then in block order).
constexpr std::size_t kEvalBlock = 4096;

/// p-quantile (0..1) of v (copied; nth_element is deterministic for the same input).
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

struct Basis {
  Eigen::Vector3d a, b1, b2, p;
};

Basis make_basis(const Eigen::Vector3d& axis, const Eigen::Vector3d& p) {
  Basis b;
  b.a = axis.normalized();
  Eigen::Index k = 0;
  b.a.cwiseAbs().minCoeff(&k);
  b.b1 = b.a.cross(Eigen::Vector3d::Unit(k)).normalized();
  b.b2 = b.a.cross(b.b1);
  // Keep p the foot of the perpendicular from the origin (the points' centre): heights stay small.
  b.p = p - b.a * b.a.dot(p);
  return b;
}

struct Params {
  double t1 = 0, t2 = 0, s1 = 0, s2 = 0;  // tilts (rad) and shifts (mm)
};

void apply(const Basis& b, const Params& q, Eigen::Vector3d& a, Eigen::Vector3d& p) {
  a = (b.a + q.t1 * b.b1 + q.t2 * b.b2).normalized();
  p = b.p + q.s1 * b.b1 + q.s2 * b.b2;
}

/// Constants of one LM iteration (see the file comment).
struct Setup {
  double zc = 0, scale = 1, phi0 = 0, dphi = 1;
  int knots = 16;
  double smooth = 0;
  bool base_low = true;
  std::vector<std::uint32_t> rim;  // indices of the rim samples
  std::vector<double> weight;      // sqrt of the Huber weight, per point
};

struct Eval {
  std::vector<double> residual;  // surface residuals, then rim residuals
  Eigen::VectorXd coef;          // spline knot values (rho)
  std::vector<double> r, z, phi;  // per point, for the final statistics
  double cost() const {
    double c = 0;
    for (double e : residual) c += e * e;
    return c;
  }
};

Eval evaluate(const std::vector<Eigen::Vector3d>& pts, const Basis& b, const Setup& s, const Params& q,
              bool keep_geometry) {
  Eigen::Vector3d a, p;
  apply(b, q, a, p);
  const std::size_t n = pts.size();
  const int K = s.knots;
  std::vector<double> rho(n), frac(n);
  std::vector<int> knot(n);
  Eval ev;
  if (keep_geometry) {
    ev.r.resize(n);
    ev.z.resize(n);
    ev.phi.resize(n);
  }
  // Tridiagonal normal equations of the weighted spline fit (diagonal, upper diagonal, right-hand
  // side), summed per block of kEvalBlock points in parallel and then over the blocks in block
  // order: the same sums, bit for bit, whatever the thread count.
  const std::size_t blocks = (n + kEvalBlock - 1) / kEvalBlock;
  std::vector<double> part(blocks * 3 * static_cast<std::size_t>(K), 0.0);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t blk) {
    double* dg = part.data() + blk * 3 * static_cast<std::size_t>(K);
    double* up = dg + K;
    double* rh = up + K;
    const std::size_t end = std::min(n, (blk + 1) * kEvalBlock);
    for (std::size_t i = blk * kEvalBlock; i < end; ++i) {
      const Eigen::Vector3d d = pts[i] - p;
      const double z = d.dot(a);
      const double r = (d - z * a).norm();
      const double zh = (z - s.zc) * s.scale;
      const double phi = std::atan2(zh, r);
      rho[i] = std::hypot(r, zh);
      // Beyond the end knots the spline continues linearly (f < 0 or f > 1): a trial axis that
      // moves points past the knot range is not penalised for it (clamping made the cost stick to
      // the axis the knots were placed for).
      const double t = (phi - s.phi0) / s.dphi;
      const int k = std::clamp(static_cast<int>(std::floor(t)), 0, K - 2);
      const double f = t - k;
      knot[i] = k;
      frac[i] = f;
      const double w2 = s.weight[i] * s.weight[i];
      dg[k] += w2 * (1 - f) * (1 - f);
      up[k] += w2 * (1 - f) * f;
      dg[k + 1] += w2 * f * f;
      rh[k] += w2 * (1 - f) * rho[i];
      rh[k + 1] += w2 * f * rho[i];
      if (keep_geometry) {
        ev.r[i] = r;
        ev.z[i] = z;
        ev.phi[i] = phi;
      }
    }
  });
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(K, K);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(K);
  for (std::size_t blk = 0; blk < blocks; ++blk) {
    const double* dg = part.data() + blk * 3 * static_cast<std::size_t>(K);
    for (int k = 0; k < K; ++k) {
      A(k, k) += dg[k];
      if (k + 1 < K) A(k, k + 1) += dg[K + k];
      rhs[k] += dg[2 * K + k];
    }
  }
  for (int k = 0; k + 1 < K; ++k) A(k + 1, k) = A(k, k + 1);
  for (int k = 1; k + 1 < K; ++k) {  // mu * D2^T D2, D2 row = (1, -2, 1) at k-1, k, k+1
    const int idx[3] = {k - 1, k, k + 1};
    const double c[3] = {1, -2, 1};
    for (int u = 0; u < 3; ++u)
      for (int v = 0; v < 3; ++v) A(idx[u], idx[v]) += s.smooth * c[u] * c[v];
  }
  A.diagonal().array() += 1e-12 * (1.0 + A.diagonal().maxCoeff());
  ev.coef = A.ldlt().solve(rhs);
  ev.residual.resize(n + s.rim.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kEvalBlock), [&](const tbb::blocked_range<std::size_t>& R) {
    for (std::size_t i = R.begin(); i < R.end(); ++i) {
      const int k = knot[i];
      const double f = frac[i];
      ev.residual[i] = s.weight[i] * (rho[i] - ((1 - f) * ev.coef[k] + f * ev.coef[k + 1]));
    }
  });
  if (!s.rim.empty()) {
    std::vector<double> h(s.rim.size());
    double mean = 0;
    for (std::size_t j = 0; j < s.rim.size(); ++j) {
      h[j] = (pts[s.rim[j]] - p).dot(a);
      mean += h[j];
    }
    mean /= static_cast<double>(h.size());
    for (std::size_t j = 0; j < h.size(); ++j) ev.residual[n + j] = h[j] - mean;
  }
  return ev;
}

/// The wider end of the points along a (heights z, radii r): true when it is the low end.
bool wide_end_is_low(const std::vector<double>& z, const std::vector<double>& r, double zlo, double zhi) {
  const double band = 0.1 * (zhi - zlo);
  double lo = 0, hi = 0;
  std::size_t nlo = 0, nhi = 0;
  for (std::size_t i = 0; i < z.size(); ++i) {
    if (z[i] <= zlo + band) {
      lo += r[i];
      ++nlo;
    } else if (z[i] >= zhi - band) {
      hi += r[i];
      ++nhi;
    }
  }
  const double mlo = nlo ? lo / static_cast<double>(nlo) : 0.0;
  const double mhi = nhi ? hi / static_cast<double>(nhi) : 0.0;
  return mlo >= mhi;
}

/// Rim samples: per azimuth sector the point lowest from the base side, then a robust plane fit
/// (heights against the two in-plane coordinates) keeps the samples that lie on one plane.
std::vector<std::uint32_t> find_rim(const std::vector<Eigen::Vector3d>& pts, const Basis& b, bool base_low,
                                    double tol_mm, double flat_mm) {
  std::vector<std::int64_t> best(kAzimuthSectors, -1);
  std::vector<double> best_h(kAzimuthSectors, 0.0);
  std::vector<int> count(kAzimuthSectors, 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d d = pts[i] - b.p;
    const double h = base_low ? d.dot(b.a) : -d.dot(b.a);
    const double psi = std::atan2(d.dot(b.b2), d.dot(b.b1));
    int sec = static_cast<int>((psi + std::numbers::pi) / (2 * std::numbers::pi) * kAzimuthSectors);
    sec = std::clamp(sec, 0, kAzimuthSectors - 1);
    ++count[sec];
    if (best[sec] < 0 || h < best_h[sec]) {
      best[sec] = static_cast<std::int64_t>(i);
      best_h[sec] = h;
    }
  }
  std::vector<std::uint32_t> rim;
  for (int k = 0; k < kAzimuthSectors; ++k)
    if (best[k] >= 0 && count[k] >= 5) rim.push_back(static_cast<std::uint32_t>(best[k]));
  const std::size_t populated = rim.size();
  double tilt = 0, rms = 0;
  for (int round = 0; round < 4 && rim.size() >= 6; ++round) {
    Eigen::MatrixXd M(rim.size(), 3);
    Eigen::VectorXd y(rim.size());
    for (std::size_t j = 0; j < rim.size(); ++j) {
      const Eigen::Vector3d d = pts[rim[j]] - b.p;
      M(static_cast<Eigen::Index>(j), 0) = 1;
      M(static_cast<Eigen::Index>(j), 1) = d.dot(b.b1);
      M(static_cast<Eigen::Index>(j), 2) = d.dot(b.b2);
      y[static_cast<Eigen::Index>(j)] = base_low ? d.dot(b.a) : -d.dot(b.a);
    }
    const Eigen::Vector3d c = M.colPivHouseholderQr().solve(y);
    const Eigen::VectorXd res = y - M * c;
    tilt = std::hypot(c[1], c[2]);
    rms = std::sqrt(res.squaredNorm() / static_cast<double>(rim.size()));
    std::vector<double> absres(rim.size());
    for (std::size_t j = 0; j < rim.size(); ++j) absres[j] = std::abs(res[static_cast<Eigen::Index>(j)]);
    const double limit = std::max(3.0 * 1.4826 * quantile(absres, 0.5), tol_mm);
    std::vector<std::uint32_t> keep;
    for (std::size_t j = 0; j < rim.size(); ++j)
      if (absres[j] <= limit) keep.push_back(rim[j]);
    if (keep.size() == rim.size()) break;
    rim = std::move(keep);
  }
  // A clean rim is a plane through nearly every populated sector. When a quarter or more of the
  // sectors end elsewhere (a scan from one side: there the lowest point is an occlusion edge), the
  // samples are not trusted and the surface alone decides.
  // A trusted rim is also nearly perpendicular to the (surface-fitted) axis and flat to 1 % of
  // the radius.
  if (rim.size() < 12 || 4 * rim.size() < 3 * populated || tilt > std::tan(5 * std::numbers::pi / 180) ||
      rms > flat_mm)
    rim.clear();
  return rim;
}

Setup make_setup(const std::vector<Eigen::Vector3d>& pts, const Basis& b, const RevolutionOptions& o,
                 bool robust, bool with_rim) {
  const std::size_t n = pts.size();
  std::vector<double> z(n), r(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = pts[i] - b.p;
    z[i] = d.dot(b.a);
    r[i] = (d - z[i] * b.a).norm();
  }
  const double zlo = quantile(z, 0.005), zhi = quantile(z, 0.995);
  const double R = std::max(quantile(r, 0.99), 1e-9);
  const double H = std::max(zhi - zlo, 1e-3 * R);
  Setup s;
  s.zc = 0.5 * (zlo + zhi);
  s.scale = R / H;
  double pmin = 1e300, pmax = -1e300;
  for (std::size_t i = 0; i < n; ++i) {
    const double phi = std::atan2((z[i] - s.zc) * s.scale, r[i]);
    pmin = std::min(pmin, phi);
    pmax = std::max(pmax, phi);
  }
  s.knots = static_cast<int>(std::clamp<std::size_t>(n / 150, 16, 128));
  const double pad = 0.02 * std::max(pmax - pmin, 1e-6);
  s.phi0 = pmin - pad;
  s.dphi = (pmax - pmin + 2 * pad) / (s.knots - 1);
  s.weight.assign(n, 1.0);
  s.smooth = 1e-3 * static_cast<double>(n) / s.knots;
  s.base_low = o.orientation_known ? true : wide_end_is_low(z, r, zlo, zhi);
  if (with_rim) s.rim = o.rim.empty() ? find_rim(pts, b, s.base_low, 1e-3 * R, 1e-2 * R) : o.rim;
  if (robust) {
    // Huber weights from the residuals at the current axis.
    const Eval ev = evaluate(pts, b, s, Params{}, false);
    std::vector<double> a(n);
    for (std::size_t i = 0; i < n; ++i) a[i] = std::abs(ev.residual[i]);
    const double sigma = std::max(1.4826 * quantile(a, 0.5), 1e-9 * R);
    for (std::size_t i = 0; i < n; ++i) {
      const double e = a[i];
      s.weight[i] = e <= kHuber * sigma ? 1.0 : std::sqrt(kHuber * sigma / e);
    }
  }
  return s;
}

/// Distance from (r, z) to the segment (r0, z0)-(r1, z1).
double segment_distance(double r, double z, double r0, double z0, double r1, double z1) {
  const double ur = r1 - r0, uz = z1 - z0;
  const double len2 = ur * ur + uz * uz;
  double t = len2 > 0 ? ((r - r0) * ur + (z - z0) * uz) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(r - (r0 + t * ur), z - (z0 + t * uz));
}

/// Standard deviation (rad) of the axis tilt that the surface residuals alone allow at the basis
/// axis, with the position free (see RevolutionFit::axis_sigma_rad): Gauss-Newton covariance
/// sigma^2 (J^T J)^-1 of the 4 parameters, whose tilt block is the inverse of the Schur complement
/// S = A_tt - A_ts A_ss^-1 A_st; the largest tilt deviation is sigma / sqrt(lambda_min(S)).
double axis_sigma(const std::vector<Eigen::Vector3d>& pts, const Basis& b, const Setup& s, const Eval& e0,
                  double h_ang, double h_pos) {
  const std::size_t n = pts.size();
  if (n < 8) return 0.0;
  std::vector<std::vector<double>> col(4);
  for (int j = 0; j < 4; ++j) {
    Params q;
    const double h = j < 2 ? h_ang : h_pos;
    (j == 0 ? q.t1 : j == 1 ? q.t2 : j == 2 ? q.s1 : q.s2) = h;
    const Eval ej = evaluate(pts, b, s, q, false);
    col[static_cast<std::size_t>(j)].resize(n);
    for (std::size_t i = 0; i < n; ++i) col[static_cast<std::size_t>(j)][i] = (ej.residual[i] - e0.residual[i]) / h;
  }
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  double ss = 0;
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector4d g(col[0][i], col[1][i], col[2][i], col[3][i]);
    A.noalias() += g * g.transpose();
    ss += e0.residual[i] * e0.residual[i];
  }
  const double sigma = std::sqrt(ss / static_cast<double>(n - 4));
  const Eigen::Matrix2d Ass = A.bottomRightCorner<2, 2>();
  const Eigen::Matrix2d S = A.topLeftCorner<2, 2>() - A.topRightCorner<2, 2>() * Ass.ldlt().solve(A.bottomLeftCorner<2, 2>());
  const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(S).eigenvalues()[0];
  // A flat direction (a sphere) leaves lmin at rounding level: report "undetermined" as pi.
  if (!(lmin > 0)) return std::numbers::pi;
  return std::min(std::numbers::pi, sigma / std::sqrt(lmin));
}

}  // namespace

RevolutionFit fit_revolution(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& axis0,
                             const Eigen::Vector3d& point0, const RevolutionOptions& o) {
  Basis b = make_basis(axis0, point0);
  const std::size_t n = pts.size();
  double spread = 0;
  for (const auto& q : pts) spread += (q - b.p).squaredNorm();
  spread = std::sqrt(spread / static_cast<double>(std::max<std::size_t>(n, 1)));
  const double h_ang = 1e-6, h_pos = 1e-6 * std::max(spread, 1e-3);
  const int np = o.fix_direction ? 2 : 4;
  double lambda = 1e-3;
  RevolutionFit fit;
  // Phase 0: the surface alone; phase 1: surface + rim, from the converged surface axis (a rim
  // found about a poor axis mixes in occlusion edges and would pull the fit away).
  int phase = o.rim.empty() ? 0 : 1;  // a given rim is trusted from the start
  for (int it = 0; it < o.max_iterations; ++it) {
    const Setup s = make_setup(pts, b, o, phase == 1, phase == 1);
    const Eval e0 = evaluate(pts, b, s, Params{}, false);
    const double c0 = e0.cost();
    const std::size_t m = e0.residual.size();
    Eigen::MatrixXd J(static_cast<Eigen::Index>(m), np);
    for (int j = 0; j < np; ++j) {
      Params q;
      const int pj = o.fix_direction ? j + 2 : j;
      const double h = pj < 2 ? h_ang : h_pos;
      (pj == 0 ? q.t1 : pj == 1 ? q.t2 : pj == 2 ? q.s1 : q.s2) = h;
      const Eval ej = evaluate(pts, b, s, q, false);
      for (std::size_t i = 0; i < m; ++i)
        J(static_cast<Eigen::Index>(i), j) = (ej.residual[i] - e0.residual[i]) / h;
    }
    const Eigen::Map<const Eigen::VectorXd> r0(e0.residual.data(), static_cast<Eigen::Index>(m));
    const Eigen::MatrixXd JtJ = J.transpose() * J;
    const Eigen::VectorXd Jtr = J.transpose() * r0;
    bool accepted = false;
    Params step;
    for (int tries = 0; tries < 12; ++tries) {
      Eigen::MatrixXd Aug = JtJ;
      for (int j = 0; j < np; ++j) Aug(j, j) += lambda * std::max(JtJ(j, j), 1e-12);
      const Eigen::VectorXd d = Aug.ldlt().solve(-Jtr);
      Params q;
      for (int j = 0; j < np; ++j) {
        const int pj = o.fix_direction ? j + 2 : j;
        (pj == 0 ? q.t1 : pj == 1 ? q.t2 : pj == 2 ? q.s1 : q.s2) = d[j];
      }
      if (!d.allFinite()) break;
      const double c1 = evaluate(pts, b, s, q, false).cost();
      if (c1 < c0) {
        accepted = true;
        step = q;
        lambda = std::max(lambda / 3, 1e-9);
        break;
      }
      lambda *= 4;
    }
    fit.iterations = it + 1;
    bool converged = !accepted;
    if (accepted) {
      Eigen::Vector3d a, p;
      apply(b, step, a, p);
      b = make_basis(a, p);
      const double ang = std::hypot(step.t1, step.t2), pos = std::hypot(step.s1, step.s2);
      converged = ang < 1e-8 && pos < 1e-6 * std::max(spread, 1.0);
    }
    if (converged) {
      if (phase == 1) break;
      phase = 1;
      lambda = 1e-3;
    }
  }

  // Final statistics at the converged axis (unweighted distances, in mm).
  Setup s = make_setup(pts, b, o, true, true);
  const Eval ev = evaluate(pts, b, s, Params{}, true);
  if (!o.fix_direction) fit.axis_sigma_rad = axis_sigma(pts, b, s, ev, h_ang, h_pos);
  const int K = s.knots;
  std::vector<double> kr(K), kz(K);
  for (int k = 0; k < K; ++k) {
    const double phi = s.phi0 + k * s.dphi;
    kr[k] = ev.coef[k] * std::cos(phi);
    kz[k] = s.zc + ev.coef[k] * std::sin(phi) / s.scale;
  }
  std::vector<double> dist(n);
  double sum2 = 0, rsum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const int k = std::clamp(static_cast<int>(std::floor((ev.phi[i] - s.phi0) / s.dphi)), 0, K - 2);
    double best = 1e300;
    for (int j = std::max(0, k - 2); j <= std::min(K - 2, k + 2); ++j)
      best = std::min(best, segment_distance(ev.r[i], ev.z[i], kr[j], kz[j], kr[j + 1], kz[j + 1]));
    dist[i] = best;
    sum2 += best * best;
    rsum += ev.r[i];
  }
  fit.rms_mm = std::sqrt(sum2 / static_cast<double>(n));
  {
    std::vector<double> d2 = dist;
    const double cut = quantile(d2, 0.95);
    double t2 = 0;
    std::size_t nt = 0;
    for (double d : dist)
      if (d <= cut) {
        t2 += d * d;
        ++nt;
      }
    fit.trimmed_rms_mm = nt ? std::sqrt(t2 / static_cast<double>(nt)) : 0.0;
  }
  fit.mean_radius_mm = rsum / static_cast<double>(n);

  // Orientation (base -> apex), base height from the rim samples, radius at the base.
  const double sign = s.base_low ? 1.0 : -1.0;
  std::vector<double> h(n);
  for (std::size_t i = 0; i < n; ++i) h[i] = sign * ev.z[i];
  double base_h;
  if (!s.rim.empty()) {
    std::vector<double> rh;
    for (std::uint32_t j : s.rim) rh.push_back(h[j]);
    base_h = quantile(rh, 0.5);
  } else {
    base_h = quantile(h, 0.001);
  }
  // The apex: the highest point that lies on the fitted surface (a pointed tip has few points,
  // so a quantile would cut it; off-surface outliers are excluded by their distance).
  const double on_surface = 4.0 * fit.trimmed_rms_mm + 1e-3 * fit.mean_radius_mm;
  double top_h = base_h;
  for (std::size_t i = 0; i < n; ++i)
    if (dist[i] <= on_surface) top_h = std::max(top_h, h[i]);
  fit.height = std::max(0.0, top_h - base_h);
  fit.axis = sign * b.a;
  fit.origin = b.p + fit.axis * base_h;
  fit.rim_points = s.rim.size();
  std::vector<double> rb;
  for (std::size_t i = 0; i < n; ++i)
    if (h[i] <= base_h + 0.05 * fit.height) rb.push_back(ev.r[i]);
  const double rmax = quantile(ev.r, 0.99);
  fit.base_to_max_radius = rmax > 0 && !rb.empty() ? quantile(rb, 0.5) / rmax : 0.0;
  return fit;
}

}  // namespace cleanpath::align_detail
