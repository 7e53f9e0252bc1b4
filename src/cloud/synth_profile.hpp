#pragma once
// Internal to the scanner simulator: the meridian profile of a RadomeShape as a regular parametric
// curve (r(u), z(u)), u in [0, u_max], u = 0 at the base rim (r = R, z = 0) and u = u_max at the
// apex (r = 0, z = L). Parametric rather than r(z) so that shapes whose slope dr/dz is infinite at
// the apex (ellipsoid, paraboloid, von Karman, blunted cone, hemisphere) stay well conditioned:
//   ogive        u = alpha, the angle on the ogive circle:  r = R - rho + rho cos u, z = rho sin u
//   von Karman   u = pi - theta (Haack angle):              z = L sin^2(u/2), r = R/sqrt(pi) sqrt(theta - sin(2 theta)/2)
//   ellipsoid    u = latitude:                              r = R cos u, z = L sin u
//   paraboloid   u in [0, 1]:                               r = R (1 - u), z = L u (2 - u)
//   blunted cone u = arc length from the rim (cone, then the spherical cap)

#include <Eigen/Core>

#include "cleanpath/cloud/synth.hpp"

namespace cleanpath::synth_detail {

struct ProfilePoint {
  double r = 0, z = 0;    ///< radius and height (mm)
  double dr = 0, dz = 0;  ///< derivatives with respect to u (dz >= 0)
  /// Outward unit normal in the (r, z) half plane: (dz, -dr) / |(dr, dz)|; (0, 1) where the tangent
  /// vanishes (the exact von Karman tip).
  Eigen::Vector2d normal() const;
};

struct Profile {
  RadomeShapeKind kind = RadomeShapeKind::tangent_ogive;
  double L = 0, R = 0;
  double rho = 0;          ///< ogive circle radius
  double rn = 0;           ///< blunted cone: nose radius
  double beta = 0;         ///< blunted cone: cone half angle (normal = (cos beta, sin beta) on the cone)
  double zc = 0;           ///< blunted cone: cap centre height
  double cone_len = 0;     ///< blunted cone: slant length of the cone part (u where the cap starts)
  double u_max = 0;

  ProfilePoint at(double u) const;
  /// Where the profile is not smooth (the blunted cone's cone-cap junction): quadrature splits here.
  double breakpoint() const { return kind == RadomeShapeKind::blunted_cone ? cone_len : 0.0; }
};

/// Validates the shape (throws Error) and builds its profile.
Profile make_profile(const RadomeShape& shape);

/// The parameter u of the profile point closest to (rho, z) in the half plane (rho >= 0).
/// Global: every local minimum of the squared distance bracketed on a 256-sample grid is refined
/// to machine precision (Brent on its derivative), the endpoints (rim, apex) are candidates too.
double closest_param(const Profile& prof, double rho, double z);

/// 2 pi r |d(r,z)/du|: the area density per unit u.
double area_density(const ProfilePoint& p);

}  // namespace cleanpath::synth_detail
