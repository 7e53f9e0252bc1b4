// The analytic radome shapes: profile radius, normals, closest point / distance, area.
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <fmt/format.h>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "synth_profile.hpp"

namespace cleanpath {

using synth_detail::Profile;
using synth_detail::ProfilePoint;

RadomeShapeKind parse_shape(const std::string& name) {
  std::string n;
  for (char c : name) n += c == '_' ? '-' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "ogive" || n == "tangent-ogive") return RadomeShapeKind::tangent_ogive;
  if (n == "von-karman" || n == "haack" || n == "vonkarman") return RadomeShapeKind::von_karman;
  if (n == "ellipsoid") return RadomeShapeKind::ellipsoid;
  if (n == "paraboloid") return RadomeShapeKind::paraboloid;
  if (n == "blunted-cone") return RadomeShapeKind::blunted_cone;
  fail("unknown radome shape '" + name +
       "' (expected ogive, von-karman, ellipsoid, paraboloid or blunted-cone)");
}

std::string shape_name(RadomeShapeKind kind) {
  switch (kind) {
    case RadomeShapeKind::tangent_ogive: return "ogive";
    case RadomeShapeKind::von_karman: return "von-karman";
    case RadomeShapeKind::ellipsoid: return "ellipsoid";
    case RadomeShapeKind::paraboloid: return "paraboloid";
    case RadomeShapeKind::blunted_cone: return "blunted-cone";
  }
  return "?";
}

namespace synth_detail {
namespace {

constexpr double kPi = std::numbers::pi;

// h(theta) = theta - sin(2 theta) / 2, by its series where the difference cancels.
double haack_h(double t) {
  if (t < 0.1) {
    const double t2 = t * t;
    return t * t2 * (2.0 / 3.0 + t2 * (-2.0 / 15.0 + t2 * (4.0 / 315.0 + t2 * (-2.0 / 2835.0))));
  }
  return t - 0.5 * std::sin(2.0 * t);
}

}  // namespace

Eigen::Vector2d ProfilePoint::normal() const {
  const double len = std::hypot(dr, dz);
  if (!(len > 0)) return {0.0, 1.0};
  return {dz / len, -dr / len};
}

double area_density(const ProfilePoint& p) { return 2.0 * kPi * p.r * std::hypot(p.dr, p.dz); }

Profile make_profile(const RadomeShape& s) {
  s.validate();
  Profile p;
  p.kind = s.kind;
  p.L = s.length_mm;
  p.R = 0.5 * s.diameter_mm;
  switch (s.kind) {
    case RadomeShapeKind::tangent_ogive:
      p.rho = (p.R * p.R + p.L * p.L) / (2.0 * p.R);
      p.u_max = std::atan2(p.L, p.rho - p.R);
      break;
    case RadomeShapeKind::von_karman: p.u_max = kPi; break;
    case RadomeShapeKind::ellipsoid: p.u_max = 0.5 * kPi; break;
    case RadomeShapeKind::paraboloid: p.u_max = 1.0; break;
    case RadomeShapeKind::blunted_cone: {
      p.rn = s.nose_radius_mm > 0 ? s.nose_radius_mm : 0.15 * s.diameter_mm;
      p.zc = p.L - p.rn;
      // Tangency of the cone through the rim (R, 0) to the cap circle: R cos b - zc sin b = rn.
      p.beta = std::acos(p.rn / std::hypot(p.R, p.zc)) - std::atan2(p.zc, p.R);
      const double zt = p.zc + p.rn * std::sin(p.beta);
      p.cone_len = zt / std::cos(p.beta);
      p.u_max = p.cone_len + p.rn * (0.5 * kPi - p.beta);
      break;
    }
  }
  return p;
}

ProfilePoint Profile::at(double u) const {
  u = std::clamp(u, 0.0, u_max);
  ProfilePoint q;
  switch (kind) {
    case RadomeShapeKind::tangent_ogive:
      q.r = u >= u_max ? 0.0 : std::max(0.0, (R - rho) + rho * std::cos(u));
      q.z = u >= u_max ? L : rho * std::sin(u);
      q.dr = -rho * std::sin(u);
      q.dz = rho * std::cos(u);
      break;
    case RadomeShapeKind::von_karman: {
      const double th = kPi - u;  // Haack angle, pi at the base, 0 at the tip
      const double k = R / std::sqrt(kPi);
      const double h = haack_h(th);
      const double c = std::sin(0.5 * u);
      q.r = k * std::sqrt(h);
      q.z = u >= u_max ? L : L * c * c;
      const double st = std::sin(th);
      q.dr = h > 0 ? -k * st * st / std::sqrt(h) : 0.0;
      q.dz = 0.5 * L * std::sin(u);
      break;
    }
    case RadomeShapeKind::ellipsoid:
      q.r = u >= u_max ? 0.0 : R * std::cos(u);
      q.z = u >= u_max ? L : L * std::sin(u);
      q.dr = -R * std::sin(u);
      q.dz = L * std::cos(u);
      break;
    case RadomeShapeKind::paraboloid:
      q.r = R * (1.0 - u);
      q.z = L * u * (2.0 - u);
      q.dr = -R;
      q.dz = 2.0 * L * (1.0 - u);
      break;
    case RadomeShapeKind::blunted_cone:
      if (u <= cone_len) {
        q.z = u * std::cos(beta);
        q.r = R - q.z * std::tan(beta);
        q.dr = -std::sin(beta);
        q.dz = std::cos(beta);
      } else {
        const double psi = beta + (u - cone_len) / rn;  // latitude on the cap sphere
        q.r = u >= u_max ? 0.0 : rn * std::cos(psi);
        q.z = u >= u_max ? L : zc + rn * std::sin(psi);
        q.dr = -std::sin(psi);
        q.dz = std::cos(psi);
      }
      break;
  }
  return q;
}

namespace {

// Brent's root finder on [a, b] with g(a) < 0 <= g(b); converges to machine precision in u.
template <class F>
double brent_root(F g, double a, double b, double fa, double fb) {
  double c = a, fc = fa, d = b - a, e = d;
  for (int it = 0; it < 200; ++it) {
    if ((fb > 0 && fc > 0) || (fb < 0 && fc < 0)) {
      c = a;
      fc = fa;
      d = e = b - a;
    }
    if (std::abs(fc) < std::abs(fb)) {
      a = b; b = c; c = a;
      fa = fb; fb = fc; fc = fa;
    }
    const double tol = 2.0 * std::numeric_limits<double>::epsilon() * std::abs(b) + 1e-300;
    const double m = 0.5 * (c - b);
    if (std::abs(m) <= tol || fb == 0.0) return b;
    if (std::abs(e) >= tol && std::abs(fa) > std::abs(fb)) {
      double p, q, r;
      const double s = fb / fa;
      if (a == c) {
        p = 2.0 * m * s;
        q = 1.0 - s;
      } else {
        q = fa / fc;
        r = fb / fc;
        p = s * (2.0 * m * q * (q - r) - (b - a) * (r - 1.0));
        q = (q - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (p > 0) q = -q; else p = -p;
      if (2.0 * p < std::min(3.0 * m * q - std::abs(tol * q), std::abs(e * q))) {
        e = d;
        d = p / q;
      } else {
        d = m;
        e = d;
      }
    } else {
      d = m;
      e = d;
    }
    a = b;
    fa = fb;
    b += std::abs(d) > tol ? d : (m > 0 ? tol : -tol);
    fb = g(b);
  }
  return b;
}

}  // namespace

namespace {
// The sample grid of closest_param, cached per thread for the last profile used (queries come in
// long runs on one shape); a pure function of the profile, so results do not depend on the cache.
struct Grid {
  RadomeShapeKind kind{};
  double L = -1, R = -1, rn = -1;
  std::vector<double> u;
  std::vector<ProfilePoint> p;
};

const Grid& grid_for(const Profile& prof) {
  constexpr int kSamples = 256;
  thread_local Grid g;
  if (g.kind == prof.kind && g.L == prof.L && g.R == prof.R && g.rn == prof.rn && !g.u.empty()) return g;
  g.kind = prof.kind;
  g.L = prof.L;
  g.R = prof.R;
  g.rn = prof.rn;
  g.u.clear();
  g.p.clear();
  const double bp = prof.breakpoint();
  for (int i = 0; i <= kSamples; ++i) {
    const double u = prof.u_max * i / kSamples;
    // Put the blunted cone's junction on the grid so that each bracket is smooth.
    if (bp > 0 && !g.u.empty() && g.u.back() < bp && u > bp) g.u.push_back(bp);
    g.u.push_back(u);
  }
  for (double u : g.u) g.p.push_back(prof.at(u));
  return g;
}
}  // namespace

double closest_param(const Profile& prof, double rho, double z) {
  const Grid& grid = grid_for(prof);
  auto dist2 = [&](const ProfilePoint& p) { return (p.r - rho) * (p.r - rho) + (p.z - z) * (p.z - z); };
  auto grad = [&](const ProfilePoint& p) { return (p.r - rho) * p.dr + (p.z - z) * p.dz; };
  auto g = [&](double u) { return grad(prof.at(u)); };
  double best_u = 0.0, best = dist2(grid.p[0]);
  double g_prev = grad(grid.p[0]);
  for (std::size_t i = 1; i < grid.u.size(); ++i) {
    const double d = dist2(grid.p[i]), gu = grad(grid.p[i]);
    if (d < best) {
      best = d;
      best_u = grid.u[i];
    }
    if (g_prev < 0 && gu >= 0) {
      const double u = brent_root(g, grid.u[i - 1], grid.u[i], g_prev, gu);
      const double du = dist2(prof.at(u));
      if (du < best) {
        best = du;
        best_u = u;
      }
    }
    g_prev = gu;
  }
  return best_u;
}

}  // namespace synth_detail

void RadomeShape::validate() const {
  auto bad = [](const std::string& what) { fail("radome shape: " + what); };
  if (!std::isfinite(length_mm) || length_mm <= 0)
    bad(fmt::format("length must be > 0 mm (got {})", length_mm));
  if (!std::isfinite(diameter_mm) || diameter_mm <= 0)
    bad(fmt::format("diameter must be > 0 mm (got {})", diameter_mm));
  if (!std::isfinite(nose_radius_mm) || nose_radius_mm < 0)
    bad(fmt::format("nose radius must be >= 0 mm (got {})", nose_radius_mm));
  const double R = 0.5 * diameter_mm;
  if (kind == RadomeShapeKind::tangent_ogive && length_mm < R)
    bad(fmt::format("a tangent ogive needs length >= diameter/2 (got length {} mm, diameter {} mm); "
                    "use ellipsoid for a shorter radome",
                    length_mm, diameter_mm));
  if (kind == RadomeShapeKind::blunted_cone) {
    const double rn = nose_radius_mm > 0 ? nose_radius_mm : 0.15 * diameter_mm;
    if (rn >= R || rn > length_mm)
      bad(fmt::format("blunted cone: nose radius {} mm must be < diameter/2 ({} mm) and <= length ({} mm)",
                      rn, R, length_mm));
  }
}

double RadomeShape::radius_at(double z) const {
  const double L = length_mm, R = 0.5 * diameter_mm;
  if (!(z >= 0) || z > L) return 0.0;
  if (z == L) return 0.0;
  switch (kind) {
    case RadomeShapeKind::tangent_ogive: {
      const double rho = (R * R + L * L) / (2.0 * R);
      return std::max(0.0, std::sqrt(rho * rho - z * z) + R - rho);
    }
    case RadomeShapeKind::von_karman: {
      const double th = 2.0 * std::asin(std::sqrt((L - z) / L));
      return R / std::sqrt(std::numbers::pi) * std::sqrt(synth_detail::haack_h(th));
    }
    case RadomeShapeKind::ellipsoid: {
      const double t = z / L;
      return R * std::sqrt(std::max(0.0, (1.0 - t) * (1.0 + t)));
    }
    case RadomeShapeKind::paraboloid: return R * std::sqrt(1.0 - z / L);
    case RadomeShapeKind::blunted_cone: {
      const Profile p = synth_detail::make_profile(*this);
      const double zt = p.cone_len * std::cos(p.beta);
      if (z <= zt) return R - z * std::tan(p.beta);
      const double dz = z - p.zc;
      return std::sqrt(std::max(0.0, (p.rn - dz) * (p.rn + dz)));
    }
  }
  return 0.0;
}

namespace {
// Azimuth unit vector of p (x axis on the axis itself).
Eigen::Vector2d azimuth_of(const Eigen::Vector3d& p) {
  const double rho = std::hypot(p.x(), p.y());
  if (!(rho > 0)) return {1.0, 0.0};
  return {p.x() / rho, p.y() / rho};
}
}  // namespace

Eigen::Vector3d RadomeShape::normal_at(const Eigen::Vector3d& p) const {
  const Profile prof = synth_detail::make_profile(*this);
  const double u = synth_detail::closest_param(prof, std::hypot(p.x(), p.y()), p.z());
  const Eigen::Vector2d n = prof.at(u).normal();
  const Eigen::Vector2d a = azimuth_of(p);
  return {n.x() * a.x(), n.x() * a.y(), n.y()};
}

Eigen::Vector3d RadomeShape::closest_point(const Eigen::Vector3d& p) const {
  const Profile prof = synth_detail::make_profile(*this);
  const double u = synth_detail::closest_param(prof, std::hypot(p.x(), p.y()), p.z());
  const ProfilePoint q = prof.at(u);
  const Eigen::Vector2d a = azimuth_of(p);
  return {q.r * a.x(), q.r * a.y(), q.z};
}

double RadomeShape::distance_to_surface(const Eigen::Vector3d& p) const {
  const Profile prof = synth_detail::make_profile(*this);
  const double rho = std::hypot(p.x(), p.y());
  const ProfilePoint q = prof.at(synth_detail::closest_param(prof, rho, p.z()));
  return std::hypot(q.r - rho, q.z - p.z());
}

double RadomeShape::area_mm2() const {
  // Composite 10-point Gauss-Legendre over u (the density is analytic on each smooth piece).
  static constexpr std::array<double, 5> x{0.1488743389816312, 0.4333953941292472, 0.6794095682990244,
                                           0.8650633666889845, 0.9739065285171717};
  static constexpr std::array<double, 5> w{0.2955242247147529, 0.2692667026636734, 0.2190863625159820,
                                           0.1494513491505806, 0.0666713443086881};
  const Profile prof = synth_detail::make_profile(*this);
  auto integrate = [&](double a, double b) {
    constexpr int kPanels = 128;
    double sum = 0;
    for (int i = 0; i < kPanels; ++i) {
      const double lo = a + (b - a) * i / kPanels, hi = a + (b - a) * (i + 1) / kPanels;
      const double c = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
      for (std::size_t k = 0; k < x.size(); ++k)
        sum += h * w[k] * (synth_detail::area_density(prof.at(c - h * x[k])) +
                           synth_detail::area_density(prof.at(c + h * x[k])));
    }
    return sum;
  };
  const double bp = prof.breakpoint();
  if (bp > 0) return integrate(0.0, bp) + integrate(bp, prof.u_max);
  return integrate(0.0, prof.u_max);
}

ShapeSamples sample_shape(const RadomeShape& shape, double step) {
  shape.validate();
  if (!(step > 0) || !std::isfinite(step)) fail(fmt::format("surface sample step must be > 0, got {}", step));
  constexpr double kTwoPi = 2 * 3.14159265358979323846;
  // Meridian arc length on a fine grid of z (the profile is analytic: 20000 chords are exact to
  // well under a micrometre of arc per row).
  const int n = 20000;
  std::vector<double> zs(n + 1), arc(n + 1, 0.0);
  for (int k = 0; k <= n; ++k) zs[static_cast<std::size_t>(k)] = shape.length_mm * k / n;
  for (int k = 1; k <= n; ++k) {
    const auto i = static_cast<std::size_t>(k);
    arc[i] = arc[i - 1] + std::hypot(zs[i] - zs[i - 1], shape.radius_at(zs[i]) - shape.radius_at(zs[i - 1]));
  }
  const int rows = std::max(1, static_cast<int>(std::round(arc.back() / step)));
  const double ds = arc.back() / rows;
  ShapeSamples out;
  for (int r = 0; r < rows; ++r) {
    const double a = (r + 0.5) * ds;
    const auto it = std::lower_bound(arc.begin(), arc.end(), a);
    const std::size_t k = std::clamp<std::size_t>(static_cast<std::size_t>(it - arc.begin()), 1, arc.size() - 1);
    const double f = (a - arc[k - 1]) / (arc[k] - arc[k - 1]);
    const double z = zs[k - 1] + f * (zs[k] - zs[k - 1]);
    const double rho = shape.radius_at(z);
    const int m = std::max(1, static_cast<int>(std::round(kTwoPi * rho / step)));
    for (int i = 0; i < m; ++i) {
      const double th = (i + 0.5 * (r % 2)) * kTwoPi / m;
      const Eigen::Vector3d p(rho * std::cos(th), rho * std::sin(th), z);
      out.positions.push_back(p);
      out.normals.push_back(shape.normal_at(p));
      out.area_mm2.push_back(ds * kTwoPi * rho / m);
    }
  }
  return out;
}

}  // namespace cleanpath
