#pragma once
// Test radomes for the segment tests, straight from the profile formulas (part frame: +z the axis,
// base at z = 0, apex at z = L): paraboloid r(z) = R sqrt(1 - z/L), ellipsoid R sqrt(1 - (z/L)^2).
// Points are area-uniform (the profile is cut into 40 000 frustums, one picked by area, then a
// uniform height and azimuth inside it), with optional Gaussian noise along the normal and discs
// removed (holes). The true meridian arc length and area come from a 400 000-segment polyline.

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath::test {

struct TestRadome {
  enum class Kind { paraboloid, ellipsoid } kind = Kind::paraboloid;
  double R = 450, L = 1200;

  double radius(double z) const {
    if (z <= 0) return R;
    if (z >= L) return 0;
    return kind == Kind::paraboloid ? R * std::sqrt(1 - z / L) : R * std::sqrt(1 - (z / L) * (z / L));
  }
  // Height samples dense near the apex (where r' is unbounded): z = L (1 - (1 - t)^2).
  double z_of(double t) const { return L * (1 - (1 - t) * (1 - t)); }

  /// True meridian arc length between heights.
  double arc(double z0, double z1, int segments = 400000) const {
    double s = 0, zp = 0, rp = radius(0);
    for (int i = 1; i <= segments; ++i) {
      const double z = z_of(double(i) / segments), r = radius(z);
      const double a = std::clamp(zp, z0, z1), b = std::clamp(z, z0, z1);
      if (b > a) s += std::hypot(z - zp, r - rp) * (b - a) / (z - zp);
      zp = z;
      rp = r;
    }
    return s;
  }
  /// True lateral area between heights (mm²).
  double area(double z0, double z1, int segments = 400000) const {
    double a = 0, zp = 0, rp = radius(0);
    for (int i = 1; i <= segments; ++i) {
      const double z = z_of(double(i) / segments), r = radius(z);
      const double lo = std::clamp(zp, z0, z1), hi = std::clamp(z, z0, z1);
      if (hi > lo) a += 3.14159265358979323846 * (r + rp) * std::hypot(z - zp, r - rp) * (hi - lo) / (z - zp);
      zp = z;
      rp = r;
    }
    return a;
  }
};

struct Hole {
  Eigen::Vector3d centre;
  double radius;
};

inline PointCloud sample_radome(const TestRadome& shape, std::size_t n, double noise_mm, std::uint64_t seed,
                                const std::vector<Hole>& holes = {}) {
  constexpr int kSeg = 40000;
  std::vector<double> z(kSeg + 1), r(kSeg + 1), cum(kSeg + 1, 0.0);
  for (int i = 0; i <= kSeg; ++i) {
    z[i] = shape.z_of(double(i) / kSeg);
    r[i] = shape.radius(z[i]);
  }
  for (int i = 1; i <= kSeg; ++i)
    cum[i] = cum[i - 1] + (r[i] + r[i - 1]) * std::hypot(z[i] - z[i - 1], r[i] - r[i - 1]);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  PointCloud cloud;
  cloud.positions.reserve(n);
  while (cloud.positions.size() < n) {
    const double a = u(rng) * cum.back();
    const int i = std::clamp(int(std::upper_bound(cum.begin(), cum.end(), a) - cum.begin()), 1, kSeg);
    const double t = u(rng);
    const double zz = z[i - 1] + t * (z[i] - z[i - 1]);
    const double rr = r[i - 1] + t * (r[i] - r[i - 1]);
    const double phi = u(rng) * 2 * 3.14159265358979323846;
    const double dz = z[i] - z[i - 1], dr = r[i] - r[i - 1], ds = std::hypot(dz, dr);
    const double e = noise_mm > 0 ? noise_mm * g(rng) : 0.0;
    const double rn = rr + e * dz / ds, zn = zz - e * dr / ds;  // outward normal (dz, -dr)/ds in (r, z)
    const Eigen::Vector3d p(rn * std::cos(phi), rn * std::sin(phi), zn);
    bool in_hole = false;
    for (const Hole& h : holes) in_hole = in_hole || (p - h.centre).norm() < h.radius;
    if (in_hole) continue;
    cloud.positions.push_back(p.cast<float>());
  }
  return cloud;
}

}  // namespace cleanpath::test
