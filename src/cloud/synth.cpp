// The scanner simulator: area-uniform samples of an analytic radome, scanner-station visibility,
// holes, noise, outliers, a stand, a rigid pose. Randomness is counter based (splitmix64 of
// seed, stream, index): every point's numbers depend only on its index, so the output is the same
// byte for byte whatever the thread count or partition.
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/random.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "synth_profile.hpp"

namespace cleanpath {

using synth_detail::Profile;
using synth_detail::ProfilePoint;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::size_t kMaxPoints = 100'000'000;
constexpr double kMaxIncidenceDeg = 80.0;  ///< a scanner gets no return beyond this incidence
constexpr double kFlyingFraction = 0.3;    ///< share of the outliers that are flying-pixel clusters
constexpr std::size_t kClusterSize = 12;   ///< flying pixels per cluster

// ---- Counter-based random numbers ------------------------------------------------------------
enum Stream : std::uint64_t { surface = 1, noise, hole, box, flying, stand, pose_rng, inner, rim, fixture };


struct Rng {
  std::uint64_t seed;
  /// Uniform in [0, 1), 53 bits, for draw `k` of item `index` in `stream`.
  double uniform(Stream s, std::uint64_t index, std::uint64_t k) const {
    const std::uint64_t h = splitmix64(splitmix64(splitmix64(seed ^ (s * 0xd1b54a32d192ed03ULL)) ^ index) ^ k);
    return static_cast<double>(h >> 11) * 0x1.0p-53;
  }
  /// Standard normal (Box-Muller on draws 2k, 2k+1).
  double gauss(Stream s, std::uint64_t index, std::uint64_t k) const {
    const double u1 = 1.0 - uniform(s, index, 2 * k);  // (0, 1]
    const double u2 = uniform(s, index, 2 * k + 1);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
};

template <class F>
void for_each_index(std::size_t n, F f) {
  // Each index is computed independently, so the partition cannot change the result.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) f(i);
  });
}

// ---- Area-uniform sampling of the profile -----------------------------------------------------
// A table of the cumulative lateral area over u (2^14 cells, density linear in each cell); the
// inverse solves the cell's quadratic exactly, so u, and then (r(u), z(u)), are exact on the surface.
class AreaSampler {
 public:
  explicit AreaSampler(const Profile& prof)
      : AreaSampler([&prof](double u) { return synth_detail::area_density(prof.at(u)); }, prof.u_max) {}
  /// Over u in [0, u_max] with the area density `density(u)` (per unit u).
  template <class Density>
  AreaSampler(Density density, double u_max) : u_max_(u_max) {
    w_.resize(kCells + 1);
    cum_.resize(kCells + 1);
    h_ = u_max / kCells;
    for (std::size_t i = 0; i <= kCells; ++i) w_[i] = density(h_ * static_cast<double>(i));
    cum_[0] = 0;
    for (std::size_t i = 0; i < kCells; ++i) cum_[i + 1] = cum_[i] + 0.5 * h_ * (w_[i] + w_[i + 1]);
  }
  double total() const { return cum_.back(); }  ///< the area (trapezoid rule over the cells)
  double u_of(double U) const {
    const double t = U * cum_.back();
    const auto it = std::upper_bound(cum_.begin(), cum_.end(), t);
    const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(std::max<std::ptrdiff_t>(it - cum_.begin() - 1, 0)), kCells - 1);
    const double rem = t - cum_[i];
    const double a = 0.5 * (w_[i + 1] - w_[i]) / h_, b = w_[i];
    // a tau^2 + b tau = rem, stable root
    const double disc = std::max(0.0, b * b + 4.0 * a * rem);
    const double den = b + std::sqrt(disc);
    const double tau = den > 0 ? 2.0 * rem / den : 0.0;
    return std::clamp(h_ * static_cast<double>(i) + std::clamp(tau, 0.0, h_), 0.0, u_max_);
  }

 private:
  static constexpr std::size_t kCells = 1 << 14;
  double u_max_ = 0;
  double h_ = 0;
  std::vector<double> w_, cum_;
};

struct SurfaceSample {
  Eigen::Vector3d p, n;
};

SurfaceSample surface_point(const Profile& prof, double u, double phi) {
  const ProfilePoint q = prof.at(u);
  const Eigen::Vector2d n = q.normal();
  const double c = std::cos(phi), s = std::sin(phi);
  return {{q.r * c, q.r * s, q.z}, {n.x() * c, n.x() * s, n.y()}};
}

/// The inner skin of a hollow shell: the profile offset inward by the wall w, over the parameter
/// range [u0, u1] where it lies above the base plane and off the axis (synth.hpp).
struct InnerSkin {
  const Profile& prof;
  double w;
  double u0 = 0, u1 = 0;

  Eigen::Vector2d at(double u) const {  // (r, z)
    const ProfilePoint q = prof.at(u);
    const Eigen::Vector2d n = q.normal();
    return {q.r - w * n.x(), q.z - w * n.y()};
  }
  /// 2 pi r |d(r, z)/du| by central differences (a density only: its errors bend the sampling
  /// density by far less than a percent, never the positions, which are exact offsets).
  double density(double u) const {
    const double h = 1e-6 * prof.u_max;
    const double a = std::max(0.0, u - h), b = std::min(prof.u_max, u + h);
    const Eigen::Vector2d d = (at(b) - at(a)) / (b - a);
    return 2 * kPi * std::max(0.0, at(u).x()) * d.norm();
  }
  InnerSkin(const Profile& p, double wall) : prof(p), w(wall) {
    // First sign change of f on a 4096-step grid from `from`, refined by bisection.
    auto first_root = [&](auto f, double from) {
      constexpr int kSteps = 4096;
      double a = from;
      for (int k = 1; k <= kSteps; ++k) {
        double b = from + (prof.u_max - from) * k / kSteps;
        if (f(b) >= 0) {
          for (int it = 0; it < 100; ++it) {
            const double m = 0.5 * (a + b);
            (f(m) >= 0 ? b : a) = m;
          }
          return b;
        }
        a = b;
      }
      return prof.u_max;
    };
    u0 = at(0).y() >= 0 ? 0.0 : first_root([&](double u) { return at(u).y(); }, 0.0);
    u1 = first_root([&](double u) { return at(u).x() <= 0 ? 1.0 : -1.0; }, u0);
  }
};

double parse_number(const std::string& text, const std::string& whole) {
  double v = 0;
  const char* b = text.data();
  const char* e = b + text.size();
  const auto r = std::from_chars(b, e, v);
  if (text.empty() || r.ec != std::errc() || r.ptr != e || !std::isfinite(v))
    fail("--pose: '" + text + "' is not a number in '" + whole +
         "' (expected identity, random or rx,ry,rz,tx,ty,tz in degrees and mm)");
  return v;
}

void validate(const SynthParams& p) {
  p.shape.validate();
  if (p.points == 0) fail("synth: --points must be > 0");
  if (p.points > kMaxPoints) fail(fmt::format("synth: --points {} is above the limit of {}", p.points, kMaxPoints));
  if (p.views < 0) fail(fmt::format("synth: --views must be >= 0 (got {})", p.views));
  if (p.views > 1000) fail(fmt::format("synth: --views must be <= 1000 (got {})", p.views));
  if (!std::isfinite(p.noise_mm) || p.noise_mm < 0) fail(fmt::format("synth: --noise must be >= 0 mm (got {})", p.noise_mm));
  if (!std::isfinite(p.outliers) || p.outliers < 0 || p.outliers >= 1)
    fail(fmt::format("synth: --outliers must be a fraction in [0, 1) (got {})", p.outliers));
  if (p.holes < 0) fail(fmt::format("synth: --holes must be >= 0 (got {})", p.holes));
  if (p.holes > 10000) fail(fmt::format("synth: --holes must be <= 10000 (got {})", p.holes));
  if (!std::isfinite(p.hole_radius_mm) || p.hole_radius_mm <= 0)
    fail(fmt::format("synth: --hole-radius must be > 0 mm (got {})", p.hole_radius_mm));
  if (!(p.stand_fraction > 0 && p.stand_fraction <= 2))
    fail(fmt::format("synth: --stand-fraction must be in (0, 2] (got {})", p.stand_fraction));
  if (!std::isfinite(p.fixture_mm) || p.fixture_mm < 0 || p.fixture_mm > 2 * p.shape.length_mm)
    fail(fmt::format("synth: --fixture must be a ring height in [0, 2 x the length] mm (got {})", p.fixture_mm));
  if (!std::isfinite(p.inner_wall_mm) || p.inner_wall_mm < 0)
    fail(fmt::format("synth: --inner must be a wall thickness >= 0 mm (got {})", p.inner_wall_mm));
  const double R = 0.5 * p.shape.diameter_mm;
  if (p.inner_wall_mm >= 0.25 * std::min(R, p.shape.length_mm))
    fail(fmt::format("synth: --inner {} mm is too thick for a part of radius {} mm and length {} mm (at most a quarter "
                     "of the smaller)",
                     p.inner_wall_mm, R, p.shape.length_mm));
}

}  // namespace

Eigen::Isometry3d synth_pose(const std::string& pose, std::uint64_t seed) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (pose == "identity" || pose.empty()) return T;
  if (pose == "random") {
    // Shoemake's uniform random unit quaternion.
    const Rng rng{seed};
    const double u1 = rng.uniform(pose_rng, 0, 0), u2 = rng.uniform(pose_rng, 0, 1), u3 = rng.uniform(pose_rng, 0, 2);
    const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
    const Eigen::Quaterniond q(b * std::cos(2 * kPi * u3), a * std::sin(2 * kPi * u2), a * std::cos(2 * kPi * u2),
                               b * std::sin(2 * kPi * u3));
    T.linear() = q.normalized().toRotationMatrix();
    for (int k = 0; k < 3; ++k) T.translation()[k] = -2000.0 + 4000.0 * rng.uniform(pose_rng, 1, static_cast<std::uint64_t>(k));
    return T;
  }
  std::vector<double> v;
  std::string cur;
  for (char c : pose + ",") {
    if (c == ' ') continue;
    if (c == ',') {
      v.push_back(parse_number(cur, pose));
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (v.size() != 6)
    fail("--pose: expected identity, random or six numbers rx,ry,rz,tx,ty,tz (degrees, mm), got '" + pose + "'");
  const double d2r = kPi / 180.0;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(v[2] * d2r, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(v[1] * d2r, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(v[0] * d2r, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(v[3], v[4], v[5]);
  return T;
}

SynthResult synth_radome(const SynthParams& params) {
  validate(params);
  const Profile prof = synth_detail::make_profile(params.shape);
  Eigen::Isometry3d pose = synth_pose(params.pose, params.seed);
  if (params.flip) pose = pose * Eigen::Isometry3d(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()));
  const Rng rng{params.seed};
  const AreaSampler sampler(prof);
  const double L = prof.L, R = prof.R, D = 2 * R;
  const double size = std::max(L, D);

  SynthResult res;
  SynthTruth& truth = res.truth;
  truth.shape = params.shape;
  if (truth.shape.kind == RadomeShapeKind::blunted_cone) truth.shape.nose_radius_mm = prof.rn;
  truth.pose = pose;
  truth.seed = params.seed;
  truth.flip = params.flip;
  truth.inner_wall_mm = params.inner_wall_mm;

  // Scanner stations: evenly in azimuth, 1.5 * max(L, D) from the axis, heights spread over (0, L).
  const double standoff = 1.5 * size;
  const double max_range = 3.0 * size;  // never binding with this stand-off; kept for honesty
  const double cos_max_inc = std::cos(kMaxIncidenceDeg * kPi / 180.0);
  for (int j = 0; j < params.views; ++j) {
    const double phi = 2.0 * kPi * j / params.views;
    truth.stations.emplace_back(standoff * std::cos(phi), standoff * std::sin(phi), L * (j + 0.5) / params.views);
  }
  // Hole centres: area-uniform surface points.
  for (int k = 0; k < params.holes; ++k) {
    const auto kk = static_cast<std::uint64_t>(k);
    const double u = sampler.u_of(rng.uniform(hole, kk, 0));
    truth.hole_centres.push_back(surface_point(prof, u, 2 * kPi * rng.uniform(hole, kk, 1)).p);
  }

  // Surface points: 0 kept, 1 occluded, 2 in a hole.
  const std::size_t n = params.points;
  std::vector<SurfaceSample> pts(n);
  std::vector<std::uint8_t> state(n, 0);
  const double hole_r2 = params.hole_radius_mm * params.hole_radius_mm;
  for_each_index(n, [&](std::size_t i) {
    SurfaceSample s = surface_point(prof, sampler.u_of(rng.uniform(surface, i, 0)), 2 * kPi * rng.uniform(surface, i, 1));
    if (!truth.stations.empty()) {
      bool seen = false;
      for (const auto& st : truth.stations) {
        const Eigen::Vector3d v = st - s.p;
        const double dist = v.norm();
        if (dist <= max_range && s.n.dot(v) >= cos_max_inc * dist) {
          seen = true;
          break;
        }
      }
      if (!seen) state[i] = 1;
    }
    if (state[i] == 0)
      for (const auto& c : truth.hole_centres)
        if ((s.p - c).squaredNorm() <= hole_r2) {
          state[i] = 2;
          break;
        }
    if (state[i] == 0 && params.noise_mm > 0) s.p += params.noise_mm * rng.gauss(noise, i, 0) * s.n;
    pts[i] = s;
  });

  // Hollow shell: the inner skin (offset inward, area-uniform at the outer density) and the rim
  // face (annulus at z = 0), kept whole (synth.hpp).
  std::vector<SurfaceSample> inner_pts, rim_pts;
  if (params.inner_wall_mm > 0) {
    const InnerSkin skin(prof, params.inner_wall_mm);
    const AreaSampler outer_area(prof);
    const double span = skin.u1 - skin.u0;
    const AreaSampler inner_area([&](double u) { return skin.density(skin.u0 + u); }, span);
    const double per_mm2 = static_cast<double>(n) / outer_area.total();
    const double ri = std::max(0.0, skin.at(skin.u0).x());
    truth.inner_base_radius_mm = ri;
    inner_pts.resize(static_cast<std::size_t>(std::llround(per_mm2 * inner_area.total())));
    rim_pts.resize(static_cast<std::size_t>(std::llround(per_mm2 * kPi * (R * R - ri * ri))));
    for_each_index(inner_pts.size(), [&](std::size_t k) {
      const double u = skin.u0 + inner_area.u_of(rng.uniform(inner, k, 0));
      const double phi = 2 * kPi * rng.uniform(inner, k, 1);
      const Eigen::Vector2d q = skin.at(u), nn = prof.at(u).normal();
      const double c = std::cos(phi), s = std::sin(phi);
      SurfaceSample smp{{q.x() * c, q.x() * s, q.y()}, {-nn.x() * c, -nn.x() * s, -nn.y()}};
      if (params.noise_mm > 0) smp.p += params.noise_mm * rng.gauss(inner, k, 1) * smp.n;
      inner_pts[k] = smp;
    });
    for_each_index(rim_pts.size(), [&](std::size_t k) {
      const double r = std::sqrt(ri * ri + rng.uniform(rim, k, 0) * (R * R - ri * ri));
      const double phi = 2 * kPi * rng.uniform(rim, k, 1);
      SurfaceSample smp{{r * std::cos(phi), r * std::sin(phi), 0.0}, {0, 0, -1}};
      if (params.noise_mm > 0) smp.p += params.noise_mm * rng.gauss(rim, k, 1) * smp.n;
      rim_pts[k] = smp;
    });
  }

  // Outliers: uniform in the bounding box enlarged by 20 %, and flying-pixel clusters strung along
  // a station's view ray at the silhouette (where the ray grazes the surface).
  const auto n_out = static_cast<std::size_t>(std::llround(params.outliers * static_cast<double>(n)));
  const auto n_fly = static_cast<std::size_t>(std::llround(kFlyingFraction * static_cast<double>(n_out)));
  const std::size_t n_box = n_out - n_fly;
  std::vector<Eigen::Vector3d> outl(n_out);
  const Eigen::Vector3d box_c(0, 0, 0.5 * L), box_h(1.2 * R, 1.2 * R, 0.6 * L);
  auto box_point = [&](std::uint64_t k) {
    return Eigen::Vector3d(box_c + Eigen::Vector3d(box_h.x() * (2 * rng.uniform(box, k, 0) - 1),
                                                   box_h.y() * (2 * rng.uniform(box, k, 1) - 1),
                                                   box_h.z() * (2 * rng.uniform(box, k, 2) - 1)));
  };
  for_each_index(n_box, [&](std::size_t k) { outl[k] = box_point(k); });
  for_each_index(n_fly, [&](std::size_t k) {
    const std::uint64_t c = k / kClusterSize;
    // The cluster's station (a virtual one around the part when views = 0).
    Eigen::Vector3d st;
    if (!truth.stations.empty()) {
      st = truth.stations[c % truth.stations.size()];
    } else {
      const double phi = 2 * kPi * rng.uniform(flying, c, 0);
      st = Eigen::Vector3d(standoff * std::cos(phi), standoff * std::sin(phi), 0.5 * L);
    }
    const double st_phi = std::atan2(st.y(), st.x()), st_d = std::hypot(st.x(), st.y());
    for (std::uint64_t attempt = 0; attempt < 16; ++attempt) {
      const ProfilePoint q = prof.at(sampler.u_of(rng.uniform(flying, c, 1 + 2 * attempt)));
      const Eigen::Vector2d nn = q.normal();
      if (nn.x() < 1e-3 || q.r <= 0) continue;
      // n . (s - p) = 0 on the silhouette: cos(dphi) = (n_r r - n_z (z_s - z)) / (n_r d).
      const double cd = (nn.x() * q.r - nn.y() * (st.z() - q.z)) / (nn.x() * st_d);
      if (std::abs(cd) > 1) continue;
      const double side = rng.uniform(flying, c, 2 + 2 * attempt) < 0.5 ? -1.0 : 1.0;
      const double phi = st_phi + side * std::acos(cd);
      const Eigen::Vector3d edge(q.r * std::cos(phi), q.r * std::sin(phi), q.z);
      const Eigen::Vector3d ray = (edge - st).normalized();
      // Mixed pixels lie along the ray on both sides of the edge, 10 .. 150 mm from it.
      const double t = (rng.uniform(flying, k, 100) < 0.5 ? -1.0 : 1.0) * (10.0 + 140.0 * rng.uniform(flying, k, 101));
      const Eigen::Vector3d jitter(rng.gauss(flying, k, 51), rng.gauss(flying, k, 52), rng.gauss(flying, k, 53));
      outl[n_box + k] = edge + t * ray + 1.0 * jitter;
      return;
    }
    outl[n_box + k] = box_point(n_box + k);  // no silhouette found (cannot happen for these shapes)
  });

  // Stand: an annular plate 10 mm under the rim (0.85 R .. 1.15 R) on four cylindrical legs.
  const auto n_stand = params.stand ? static_cast<std::size_t>(std::llround(params.stand_fraction * static_cast<double>(n))) : 0;
  std::vector<SurfaceSample> stand_pts(n_stand);  // the fixture's points are appended
  {
    const double zp = -10.0, ri = 0.85 * R, ro = 1.15 * R;
    const double leg_r = 0.03 * D, leg_h = 0.4 * L;
    const double a_plate = kPi * (ro * ro - ri * ri), a_leg = 2 * kPi * leg_r * leg_h;
    const double a_total = a_plate + 4 * a_leg;
    for_each_index(n_stand, [&](std::size_t k) {
      const double pick = rng.uniform(stand, k, 0) * a_total;
      const double u1 = rng.uniform(stand, k, 1), u2 = rng.uniform(stand, k, 2);
      if (pick < a_plate) {
        const double r = std::sqrt(ri * ri + u1 * (ro * ro - ri * ri)), phi = 2 * kPi * u2;
        stand_pts[k] = {{r * std::cos(phi), r * std::sin(phi), zp}, {0, 0, 1}};
      } else {
        const int leg = std::min(3, static_cast<int>((pick - a_plate) / a_leg));
        const double la = kPi / 4 + leg * kPi / 2, a = 2 * kPi * u1;
        const Eigen::Vector3d n(std::cos(a), std::sin(a), 0);
        const Eigen::Vector3d axis(R * std::cos(la), R * std::sin(la), 0);
        stand_pts[k] = {axis + leg_r * n + Eigen::Vector3d(0, 0, zp - u2 * leg_h), n};
      }
    });
  }

  // Fixture: a mounting ring (outer wall and top face) on a table, at the part's density per mm².
  if (params.fixture_mm > 0) {
    const double H = params.fixture_mm, ro = 1.04 * R, rt = 1.6 * R;
    const double per_mm2 = static_cast<double>(n) / AreaSampler(prof).total();
    const double a_wall = 2 * kPi * ro * H, a_top = kPi * (ro * ro - R * R), a_table = kPi * (rt * rt - ro * ro);
    const double a_total = a_wall + a_top + a_table;
    const auto n_fix = static_cast<std::size_t>(std::llround(per_mm2 * a_total));
    const std::size_t first = stand_pts.size();
    stand_pts.resize(first + n_fix);
    for_each_index(n_fix, [&](std::size_t k) {
      const double pick = rng.uniform(fixture, k, 0) * a_total;
      const double u1 = rng.uniform(fixture, k, 1), phi = 2 * kPi * rng.uniform(fixture, k, 2);
      const double c = std::cos(phi), sn = std::sin(phi);
      SurfaceSample smp;
      if (pick < a_wall) {
        smp = {{ro * c, ro * sn, -u1 * H}, {c, sn, 0}};
      } else {
        const bool top = pick < a_wall + a_top;
        const double r0 = top ? R : ro, r1 = top ? ro : rt;
        const double r = std::sqrt(r0 * r0 + u1 * (r1 * r1 - r0 * r0));
        smp = {{r * c, r * sn, top ? 0.0 : -H}, {0, 0, 1}};
      }
      if (params.noise_mm > 0) smp.p += params.noise_mm * rng.gauss(fixture, k, 3) * smp.n;
      stand_pts[first + k] = smp;
    });
    // With stations, only what one of them sees (incidence <= 80 deg; the part's shadow is not
    // cast): a one-sided scan sees one side of the ring and of the table too.
    if (!truth.stations.empty()) {
      std::size_t o = first;
      for (std::size_t k = first; k < stand_pts.size(); ++k) {
        const SurfaceSample& smp = stand_pts[k];
        bool seen = false;
        for (const auto& st : truth.stations) {
          const Eigen::Vector3d v = st - smp.p;
          if (smp.n.dot(v) >= cos_max_inc * v.norm()) {
            seen = true;
            break;
          }
        }
        if (seen) stand_pts[o++] = smp;
      }
      stand_pts.resize(o);
    }
  }

  // Assemble in the file frame: surface points (in sample order), outliers, stand.
  for (std::size_t i = 0; i < n; ++i) {
    if (state[i] == 1) ++truth.occluded_removed;
    if (state[i] == 2) ++truth.hole_removed;
  }
  truth.surface_points = n - truth.occluded_removed - truth.hole_removed;
  truth.outlier_points = n_out;
  truth.stand_points = stand_pts.size();
  truth.inner_points = inner_pts.size();
  truth.rim_points = rim_pts.size();
  const std::size_t total = truth.surface_points + inner_pts.size() + rim_pts.size() + n_out + stand_pts.size();
  PointCloud& cloud = res.cloud;
  cloud.positions.resize(total);
  cloud.normals.resize(total);
  res.label.resize(total);
  const Eigen::Matrix3d rot = pose.linear();
  std::size_t o = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (state[i] != 0) continue;
    cloud.positions[o] = (pose * pts[i].p).cast<float>();
    cloud.normals[o] = (rot * pts[i].n).cast<float>();
    res.label[o++] = 0;
  }
  for (const auto* sheet : {&inner_pts, &rim_pts})
    for (const SurfaceSample& smp : *sheet) {
      cloud.positions[o] = (pose * smp.p).cast<float>();
      cloud.normals[o] = (rot * smp.n).cast<float>();
      res.label[o++] = 3;
    }
  for (std::size_t k = 0; k < n_out; ++k) {
    cloud.positions[o] = (pose * outl[k]).cast<float>();
    cloud.normals[o] = Eigen::Vector3f::Zero();  // an outlier has no surface
    res.label[o++] = 1;
  }
  for (std::size_t k = 0; k < stand_pts.size(); ++k) {
    cloud.positions[o] = (pose * stand_pts[k].p).cast<float>();
    cloud.normals[o] = (rot * stand_pts[k].n).cast<float>();
    res.label[o++] = 2;
  }
  return res;
}

// ---- Truth file -------------------------------------------------------------------------------
namespace {
using ojson = nlohmann::ordered_json;

ojson vec3(const Eigen::Vector3d& v) { return ojson::array({v.x(), v.y(), v.z()}); }
}  // namespace

std::string truth_to_json(const SynthTruth& t, const SynthParams& p) {
  ojson j;
  j["generator"] = "cleanpath synth radome";
  j["frame"] = "shape frame: axis +z, base circle in z = 0, apex at z = length_mm; p_file = pose_shape_to_file * p_shape";
  j["shape"] = {{"kind", shape_name(t.shape.kind)},
                {"length_mm", t.shape.length_mm},
                {"diameter_mm", t.shape.diameter_mm},
                {"nose_radius_mm", t.shape.nose_radius_mm}};
  ojson m = ojson::array();
  const Eigen::Matrix4d M = t.pose.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.push_back(M(r, c));
  j["pose_shape_to_file"] = m;
  j["counts"] = {{"cloud_points", t.surface_points + t.inner_points + t.rim_points + t.outlier_points + t.stand_points},
                 {"surface_points", t.surface_points},
                 {"inner_points", t.inner_points},
                 {"rim_points", t.rim_points},
                 {"outlier_points", t.outlier_points},
                 {"stand_points", t.stand_points},
                 {"hole_removed", t.hole_removed},
                 {"occluded_removed", t.occluded_removed}};
  j["hollow"] = {{"inner_wall_mm", t.inner_wall_mm}, {"inner_base_radius_mm", t.inner_base_radius_mm},
                 {"note", "outer skin = the shape; inner skin = the shape offset inward by inner_wall_mm (cut at z = 0); "
                          "rim face = annulus at z = 0 between inner_base_radius_mm and the base radius; labels 3"}};
  j["flip"] = t.flip;
  j["seed"] = t.seed;
  j["params"] = {{"points", p.points},     {"views", p.views},   {"noise_mm", p.noise_mm},
                 {"outliers", p.outliers}, {"holes", p.holes},   {"hole_radius_mm", p.hole_radius_mm},
                 {"stand", p.stand},       {"fixture_mm", p.fixture_mm}, {"pose", p.pose},     {"inner_wall_mm", p.inner_wall_mm},
                 {"flip", p.flip}};
  ojson holes = ojson::array();
  for (const auto& c : t.hole_centres) holes.push_back(vec3(c));
  j["hole_centres_mm"] = holes;
  ojson st = ojson::array();
  for (const auto& s : t.stations) st.push_back(vec3(s));
  j["stations_mm"] = st;
  return j.dump(2) + "\n";
}

namespace {

struct TruthReader {
  const std::filesystem::path& path;

  [[noreturn]] void bad(const std::string& key, const std::string& what) const {
    fail(path, "truth file: " + what, Location::at_key(key));
  }
  const nlohmann::json& need(const nlohmann::json& obj, const std::string& prefix, const char* key) const {
    const std::string full = prefix.empty() ? key : prefix + "." + key;
    if (!obj.is_object() || !obj.contains(key)) bad(full, "missing '" + full + "'");
    return obj.at(key);
  }
  double number(const nlohmann::json& v, const std::string& key) const {
    if (!v.is_number() || !std::isfinite(v.get<double>())) bad(key, "'" + key + "' must be a finite number");
    return v.get<double>();
  }
  std::size_t count(const nlohmann::json& v, const std::string& key) const {
    if (!v.is_number_unsigned()) bad(key, "'" + key + "' must be a non-negative integer");
    return v.get<std::size_t>();
  }
  std::vector<Eigen::Vector3d> points(const nlohmann::json& v, const std::string& key) const {
    if (!v.is_array()) bad(key, "'" + key + "' must be an array of [x, y, z]");
    std::vector<Eigen::Vector3d> out;
    for (const auto& e : v) {
      if (!e.is_array() || e.size() != 3) bad(key, "'" + key + "' must be an array of [x, y, z]");
      out.emplace_back(number(e[0], key), number(e[1], key), number(e[2], key));
    }
    return out;
  }
};

}  // namespace

SynthTruth read_truth(const std::filesystem::path& path) {
  const MappedFile file(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(file.view());
  } catch (const nlohmann::json::parse_error& e) {
    fail(path, "truth file is not valid JSON", Location::byte(e.byte > 0 ? e.byte - 1 : 0));
  }
  const TruthReader rd{path};
  if (!j.is_object()) fail(path, "truth file: expected a JSON object");
  SynthTruth t;
  const auto& sh = rd.need(j, "", "shape");
  const auto& kind = rd.need(sh, "shape", "kind");
  if (!kind.is_string()) rd.bad("shape.kind", "'shape.kind' must be a string");
  try {
    t.shape.kind = parse_shape(kind.get<std::string>());
  } catch (const Error& e) {
    rd.bad("shape.kind", e.message());
  }
  t.shape.length_mm = rd.number(rd.need(sh, "shape", "length_mm"), "shape.length_mm");
  t.shape.diameter_mm = rd.number(rd.need(sh, "shape", "diameter_mm"), "shape.diameter_mm");
  t.shape.nose_radius_mm = rd.number(rd.need(sh, "shape", "nose_radius_mm"), "shape.nose_radius_mm");
  try {
    t.shape.validate();
  } catch (const Error& e) {
    rd.bad("shape", e.message());
  }
  const auto& m = rd.need(j, "", "pose_shape_to_file");
  if (!m.is_array() || m.size() != 16) rd.bad("pose_shape_to_file", "'pose_shape_to_file' must be 16 numbers (4x4, row-major)");
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = rd.number(m[static_cast<std::size_t>(4 * r + c)], "pose_shape_to_file");
  const Eigen::Matrix3d Rm = M.topLeftCorner<3, 3>();
  if ((Rm.transpose() * Rm - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-9 || Rm.determinant() < 0 ||
      M.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    rd.bad("pose_shape_to_file", "'pose_shape_to_file' is not a rigid transform (rotation + translation)");
  t.pose.matrix() = M;
  const auto& counts = rd.need(j, "", "counts");
  t.surface_points = rd.count(rd.need(counts, "counts", "surface_points"), "counts.surface_points");
  t.outlier_points = rd.count(rd.need(counts, "counts", "outlier_points"), "counts.outlier_points");
  t.stand_points = rd.count(rd.need(counts, "counts", "stand_points"), "counts.stand_points");
  t.hole_removed = rd.count(rd.need(counts, "counts", "hole_removed"), "counts.hole_removed");
  t.occluded_removed = rd.count(rd.need(counts, "counts", "occluded_removed"), "counts.occluded_removed");
  // Optional (truth files before the hollow shells had none): a single sheet, base down.
  if (counts.contains("inner_points")) t.inner_points = rd.count(counts.at("inner_points"), "counts.inner_points");
  if (counts.contains("rim_points")) t.rim_points = rd.count(counts.at("rim_points"), "counts.rim_points");
  if (j.contains("hollow")) {
    const auto& h = j.at("hollow");
    t.inner_wall_mm = rd.number(rd.need(h, "hollow", "inner_wall_mm"), "hollow.inner_wall_mm");
    t.inner_base_radius_mm = rd.number(rd.need(h, "hollow", "inner_base_radius_mm"), "hollow.inner_base_radius_mm");
  }
  if (j.contains("flip")) {
    if (!j.at("flip").is_boolean()) rd.bad("flip", "'flip' must be true or false");
    t.flip = j.at("flip").get<bool>();
  }
  const auto& seed = rd.need(j, "", "seed");
  if (!seed.is_number_unsigned()) rd.bad("seed", "'seed' must be a non-negative integer");
  t.seed = seed.get<std::uint64_t>();
  t.hole_centres = rd.points(rd.need(j, "", "hole_centres_mm"), "hole_centres_mm");
  t.stations = rd.points(rd.need(j, "", "stations_mm"), "stations_mm");
  return t;
}

}  // namespace cleanpath
