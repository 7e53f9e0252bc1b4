#pragma once
// Test-only synthetic radomes with known pose, independent of the simulator (cloud/synth.hpp) so
// the alignment tests check against formulas, not against another stage's code: area-uniform
// points on an analytic profile r(z) (base z = 0 radius D/2, apex z = L), Gaussian noise along
// the true normal, optionally only the side facing one viewing direction (back-face culling, exact
// visibility for these convex shapes seen from far away), then a rigid pose.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath::test {

enum class Profile { paraboloid, ellipsoid, ogive, von_karman, cone };

inline std::string profile_name(Profile p) {
  switch (p) {
    case Profile::paraboloid: return "paraboloid";
    case Profile::ellipsoid: return "ellipsoid";
    case Profile::ogive: return "ogive";
    case Profile::von_karman: return "von_karman";
    case Profile::cone: return "cone";
  }
  return "?";
}

/// r(z) for 0 <= z <= L, base radius R.
inline double profile_radius(Profile p, double R, double L, double z) {
  z = std::clamp(z, 0.0, L);
  switch (p) {
    case Profile::paraboloid: return R * std::sqrt(std::max(0.0, 1 - z / L));
    case Profile::ellipsoid: return R * std::sqrt(std::max(0.0, 1 - (z / L) * (z / L)));
    case Profile::ogive: {  // tangent ogive (needs L >= R)
      const double rho = (R * R + L * L) / (2 * R);
      return std::max(0.0, std::sqrt(std::max(0.0, rho * rho - z * z)) - (rho - R));
    }
    case Profile::von_karman: {
      const double x = L - z;  // from the tip
      const double th = std::acos(std::clamp(1 - 2 * x / L, -1.0, 1.0));
      return R / std::sqrt(std::numbers::pi) * std::sqrt(std::max(0.0, th - std::sin(2 * th) / 2));
    }
    case Profile::cone: return R * (1 - z / L);
  }
  return 0;
}

struct TestRadome {
  PointCloud cloud;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< shape -> scan
  Eigen::Vector3d axis() const { return pose.linear() * Eigen::Vector3d::UnitZ(); }
  Eigen::Vector3d origin() const { return pose.translation(); }
};

struct TestRadomeParams {
  Profile profile = Profile::paraboloid;
  double diameter = 900, length = 900;
  std::size_t points = 100000;
  double noise = 0.3;
  bool one_sided = false;
  Eigen::Vector3d view = Eigen::Vector3d(1, 0, 0.3).normalized();  ///< towards the scanner (shape frame)
  bool random_pose = true;
  std::uint64_t seed = 1;
};

inline Eigen::Isometry3d random_pose(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  std::uniform_real_distribution<double> t(-1000, 1000);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(t(rng), t(rng), t(rng));
  return T;
}

inline TestRadome make_radome(const TestRadomeParams& p) {
  std::mt19937_64 rng(p.seed);
  const double R = p.diameter / 2, L = p.length;
  constexpr int kSteps = 4000;
  std::vector<double> zs(kSteps + 1), rs(kSteps + 1), cdf(kSteps + 1, 0.0);
  for (int k = 0; k <= kSteps; ++k) {
    zs[k] = L * k / kSteps;
    rs[k] = profile_radius(p.profile, R, L, zs[k]);
  }
  for (int k = 1; k <= kSteps; ++k)
    cdf[k] = cdf[k - 1] + 0.5 * (rs[k] + rs[k - 1]) * std::hypot(rs[k] - rs[k - 1], zs[k] - zs[k - 1]);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  TestRadome out;
  out.pose = p.random_pose ? random_pose(rng) : Eigen::Isometry3d::Identity();
  while (out.cloud.size() < p.points) {
    const double a = u(rng) * cdf[kSteps];
    const auto it = std::upper_bound(cdf.begin(), cdf.end(), a);
    const int k = std::clamp(static_cast<int>(it - cdf.begin()), 1, kSteps);
    const double t = (a - cdf[k - 1]) / std::max(cdf[k] - cdf[k - 1], 1e-300);
    // Area within a thin segment grows with r: this linear pick is exact to O(segment length).
    const double z = zs[k - 1] + t * (zs[k] - zs[k - 1]);
    const double r = rs[k - 1] + t * (rs[k] - rs[k - 1]);
    const double dr = rs[k] - rs[k - 1], dz = zs[k] - zs[k - 1], len = std::hypot(dr, dz);
    const double psi = 2 * std::numbers::pi * u(rng);
    const Eigen::Vector3d n = Eigen::Vector3d(dz * std::cos(psi), dz * std::sin(psi), -dr) / len;
    const double e = p.noise * g(rng);
    if (p.one_sided && n.dot(p.view) < 0.05) continue;
    const Eigen::Vector3d q = Eigen::Vector3d(r * std::cos(psi), r * std::sin(psi), z) + e * n;
    out.cloud.positions.push_back((out.pose * q).cast<float>());
  }
  return out;
}

inline double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / std::numbers::pi;
}

}  // namespace cleanpath::test
