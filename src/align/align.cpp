// Alignment (paper 2.1.3): the part frame from a scan. See align.hpp for the methods.
#include "cleanpath/align/align.hpp"

#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>
#include <vector>

#include <tbb/parallel_for.h>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/log.hpp"
#include "revolution.hpp"

namespace cleanpath {
namespace {

using align_detail::Pca;
using align_detail::RevolutionFit;
using align_detail::RevolutionOptions;

/// The revolution fit runs on at most this many points (evenly strided, deterministic): the axis
/// is then already determined far below the scan noise (sigma / sqrt(n)).
constexpr std::size_t kFitPoints = 60000;
/// An azimuth reference closer than this to the axis cannot define an azimuth zero.
constexpr double kParallelDeg = 1.0;
/// Automatic mode: extra start directions, and the subset size used to screen all starts.
constexpr int kNetDirections = 24;
constexpr std::size_t kScreenPoints = 6000;
/// The surface leaves the axis undecided when its Gauss-Newton tilt deviation exceeds this (rad):
/// then the rim decides (choose_rim_axis). Measured on the simulator (900 mm, 0.3 mm noise, one
/// side): ~0.005-0.05 deg for every shape from L/D 0.6 on, 0.07 deg at an ellipsoid of L/D 0.55,
/// 0.1-0.2 deg for L/D 0.5-0.51 (a sphere; the model's spline error keeps it finite).
constexpr double kAmbiguousAxisRad = 0.1 * std::numbers::pi / 180.0;
/// The surface is sphere-like (every axis through the centre fits) when a sphere fits its points
/// with at most this RMS relative to the best surface of revolution.
constexpr double kSphereLike = 1.25;
/// A rim axis is taken only when its surface fit is this close to the best (relative trimmed RMS;
/// 0.10 rejected the rim of the double-walled wok at 1.3 m, 19.7 % above a 54 deg tilted axis).
constexpr double kRimRmsSlack = 0.25;
/// Two rim circles whose normals are closer than this (and centres within 0.1 radius) are one.
constexpr double kRepeatRad = 10.0 * std::numbers::pi / 180.0;
/// Rim circles searched, and the least arc of a circle its boundary points must cover.
constexpr int kRimCircles = 4;
constexpr double kMinRimArcRad = 60.0 * std::numbers::pi / 180.0;
/// The fit with a circle's own points only places the envelope band: a few iterations do.
constexpr int kRimFirstIterations = 8;

std::string vec_text(const Eigen::Vector3d& v) { return fmt::format("{:.6g},{:.6g},{:.6g}", v.x(), v.y(), v.z()); }

double parse_number(const std::string& s, const std::string& what, const std::string& whole) {
  std::size_t b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  if (b == std::string::npos) fail(what + ": empty component in '" + whole + "'");
  const std::string t = s.substr(b, e - b + 1);
  double v = 0;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || ptr != t.data() + t.size() || !std::isfinite(v))
    fail(what + ": '" + t + "' is not a number in '" + whole + "'");
  return v;
}

/// Builds the frame from a unit axis (base -> apex), origin and azimuth reference.
void set_frame(Frame& f, const Eigen::Vector3d& axis, const Eigen::Vector3d& origin, const AlignParams& p) {
  Eigen::Vector3d ref = p.azimuth_ref ? *p.azimuth_ref : Eigen::Vector3d::UnitX();
  const double lim = std::sin(kParallelDeg * std::numbers::pi / 180.0);
  Eigen::Vector3d x = ref - axis * axis.dot(ref);
  if (x.norm() < lim * ref.norm()) {
    if (p.azimuth_ref)
      fail(fmt::format("the azimuth reference ({}) is parallel to the axis ({}) within {} deg; "
                       "choose a direction across the axis",
                       vec_text(ref), vec_text(axis), kParallelDeg));
    ref = Eigen::Vector3d::UnitY();  // scan X lies along the axis: fall back to scan Y
    x = ref - axis * axis.dot(ref);
  }
  x.normalize();
  const Eigen::Vector3d y = axis.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = axis.transpose();
  f.scan_to_part = Eigen::Isometry3d::Identity();
  f.scan_to_part.linear() = R;
  f.scan_to_part.translation() = -R * origin;
  f.axis_scan = axis;
  f.origin_scan = origin;
}

/// Rejects input from which no frame can be built (see align.hpp).
void check_degenerate(std::size_t n, const Pca& pca) {
  if (n < kMinAlignPoints)
    fail(fmt::format("has {} points; alignment needs at least {}", n, kMinAlignPoints));
  const double s1 = std::sqrt(pca.eigenvalues[0]), s2 = std::sqrt(pca.eigenvalues[1]),
               s3 = std::sqrt(pca.eigenvalues[2]);
  if (s1 < 1e-3)
    fail(fmt::format("all {} points coincide (spread {:.3g} mm); nothing to align", n, s1));
  if (s2 < 1e-3 * s1)
    fail(fmt::format("the points lie on a line (spread {:.4g} mm along it, {:.3g} mm across); a radome scan spans a volume",
                     s1, s2));
  if (s3 < 1e-3 * s1)
    fail(fmt::format("the points lie on a plane (thickness {:.3g} mm over a spread of {:.4g} mm); a radome scan spans a volume",
                     s3, s1));
}

/// The surface fit `surface` leaves the axis undecided (a sphere-like cap): choose it by the rim
/// (see align.hpp). Returns `surface` when no rim circle fits.
RevolutionFit choose_rim_axis(const std::vector<Eigen::Vector3d>& pts, const RevolutionFit& surface,
                              const align_detail::Sphere& sphere) {
  const align_detail::Boundary bd = align_detail::find_boundary(pts);
  const double tol = 0.75 * bd.spacing_mm + 3 * surface.trimmed_rms_mm;
  const auto circles = align_detail::find_rim_circles(pts, bd, tol, 0.5 * surface.mean_radius_mm, kRimCircles);
  log::debug("align: surface axis undecided (sigma {:.3g} deg): {} boundary points, spacing {:.3g} mm, {} circles, "
             "sphere r {:.4g} rms {:.3g}",
             surface.axis_sigma_rad * 180 / std::numbers::pi, bd.points.size(), bd.spacing_mm, circles.size(),
             sphere.radius, sphere.rms_mm);
  // Candidates in order of support; a later circle that repeats an earlier one (the rest of the
  // same rim, left over by the sequential RANSAC) is skipped.
  RevolutionFit chosen = surface;
  double chosen_h = 1e300;
  const double tie = 2 * tol / std::max(sphere.radius, 1e-9);
  std::vector<const align_detail::RimCircle*> seen;
  for (const auto& c : circles) {
    bool repeat = false;
    for (const auto* e : seen)
      repeat = repeat || (std::abs(e->normal.dot(c.normal)) > std::cos(kRepeatRad) &&
                          (e->centre - c.centre).norm() < 0.1 * std::max(e->radius, c.radius));
    seen.push_back(&c);
    if (repeat || c.arc_rad < kMinRimArcRad) continue;
    // Apex on the side of the surface: most points lie on that side of the rim plane.
    std::size_t above = 0;
    for (const auto& q : pts) above += (q - c.centre).dot(c.normal) > 0 ? 1 : 0;
    const Eigen::Vector3d up = 2 * above >= pts.size() ? c.normal : Eigen::Vector3d(-c.normal);
    RevolutionOptions o;
    o.orientation_known = true;
    o.rim = c.inliers;
    o.max_iterations = kRimFirstIterations;
    RevolutionFit fit = align_detail::fit_revolution(pts, up, c.centre, o);
    // The inliers lie up to a sampling spacing inside the true edge; the lower envelope of the
    // points along the arc is sharper.
    o.rim = align_detail::rim_envelope(pts, fit.axis, fit.origin, c.inliers, 3 * tol);
    o.max_iterations = RevolutionOptions{}.max_iterations;
    log::debug("align: rim envelope {} points", o.rim.size());
    if (o.rim.size() >= 6) fit = align_detail::fit_revolution(pts, fit.axis, fit.origin, o);
    const double h = std::abs((c.centre - sphere.centre).dot(fit.axis)) / std::max(sphere.radius, 1e-9);
    const bool ok = fit.base_to_max_radius >= 0.8 && fit.trimmed_rms_mm <= (1 + kRimRmsSlack) * surface.trimmed_rms_mm;
    log::debug("align: rim circle r {:.4g} mm, {} points over {:.0f} deg, axis {}: rms {:.4g} (surface {:.4g}), "
               "base/max {:.3f}, plane {:.3f} R from the sphere centre, circle normal {}{}",
               c.radius, c.inliers.size(), c.arc_rad * 180 / std::numbers::pi, vec_text(fit.axis), fit.trimmed_rms_mm,
               surface.trimmed_rms_mm, fit.base_to_max_radius, h, vec_text(c.normal), ok ? "" : " (rejected)");
    // The circle nearest a great circle is the rim (see align.hpp); within the precision of h
    // (twice the inlier tolerance) the better supported circle, found first, stays.
    if (ok && h < chosen_h - tie) {
      chosen = fit;
      chosen_h = h;
    }
  }
  return chosen;
}

}  // namespace

std::string axis_mode_name(AxisMode mode) {
  switch (mode) {
    case AxisMode::automatic: return "auto";
    case AxisMode::paper: return "paper";
    case AxisMode::x: return "x";
    case AxisMode::y: return "y";
    case AxisMode::z: return "z";
    case AxisMode::given: return "given";
  }
  return "?";
}

Eigen::Vector3d parse_direction(const std::string& text, const std::string& what) {
  std::vector<std::string> parts;
  std::string cur;
  for (char c : text) {
    if (c == ',') {
      parts.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  parts.push_back(cur);
  if (parts.size() != 3) fail(what + ": expected three numbers 'x,y,z', got '" + text + "'");
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) v[k] = parse_number(parts[static_cast<std::size_t>(k)], what, text);
  if (!(v.norm() > 1e-12)) fail(what + ": the direction '" + text + "' has zero length");
  return v;
}

AlignParams parse_axis_spec(const std::string& spec, AlignParams base) {
  std::string s;
  for (char c : spec) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (s == "auto" || s == "automatic") {
    base.mode = AxisMode::automatic;
  } else if (s == "paper") {
    base.mode = AxisMode::paper;
  } else if (s == "x" || s == "+x") {
    base.mode = AxisMode::x;
  } else if (s == "y" || s == "+y") {
    base.mode = AxisMode::y;
  } else if (s == "z" || s == "+z") {
    base.mode = AxisMode::z;
  } else if (s.find(',') != std::string::npos) {
    base.mode = AxisMode::given;
    base.given_axis = parse_direction(spec, "axis");
  } else {
    fail("axis: unknown value '" + spec + "' (expected auto, paper, x, y, z or a direction \"ax,ay,az\")");
  }
  return base;
}

Frame align(const PointCloud& cloud, const AlignParams& params) {
  const std::size_t n = cloud.size();
  std::vector<Eigen::Vector3d> all;
  all.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d q = cloud.positions[i].cast<double>();
    if (!q.allFinite()) fail(fmt::format("point {} has a non-finite coordinate", i));
    all.push_back(q);
  }
  const Pca pca = align_detail::compute_pca(all);
  check_degenerate(n, pca);
  if (params.mode == AxisMode::given && !(params.given_axis.allFinite() && params.given_axis.norm() > 1e-12))
    fail("axis: the given direction has zero length");

  Frame f;
  f.eigenvalues = pca.eigenvalues;
  f.method = axis_mode_name(params.mode);

  // Fit points: centred (conditioning) and evenly strided.
  const std::size_t stride = (n + kFitPoints - 1) / kFitPoints;
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(n / stride + 1);
  for (std::size_t i = 0; i < n; i += stride) pts.push_back(all[i] - pca.centroid);

  if (params.mode == AxisMode::paper) {
    // Eq. 7-8: X = 1st principal component, Y = 2nd, Z = X x Y; R = U^T, T = -R Q̄.
    const Eigen::Vector3d X = pca.vectors.col(0), Y = pca.vectors.col(1);
    Eigen::Matrix3d R;
    R.row(0) = X.transpose();
    R.row(1) = Y.transpose();
    R.row(2) = X.cross(Y).transpose();
    // Eq. 10: m = |z_k1| - |z_k2| for the points of largest and smallest z in P' (eq. 9).
    double zmax = -1e300, zmin = 1e300;
    for (const auto& q : all) {
      const double z = R.row(2).dot(q - pca.centroid);
      zmax = std::max(zmax, z);
      zmin = std::min(zmin, z);
    }
    const double m = std::abs(zmax) - std::abs(zmin);
    if (m < 0) {
      // Eq. 11 corrects with R1 = diag(1, 1, -1): determinant -1, a mirror image of the part that
      // no robot pose can represent. We turn the frame 180 deg about X instead, diag(1, -1, -1):
      // Z is reversed as the paper wants and the frame stays right-handed (det +1).
      R = Eigen::Vector3d(1, -1, -1).asDiagonal() * R;
    }
    f.scan_to_part = Eigen::Isometry3d::Identity();
    f.scan_to_part.linear() = R;
    f.scan_to_part.translation() = -R * pca.centroid;
    f.axis_scan = R.row(2).transpose();
    f.origin_scan = pca.centroid;
    align_detail::RevolutionOptions o;
    o.fix_direction = true;
    o.orientation_known = true;
    o.max_iterations = 0;  // measure only: how well a revolution about the paper's Z fits
    const RevolutionFit ev = align_detail::fit_revolution(pts, f.axis_scan, Eigen::Vector3d::Zero(), o);
    f.fit_rms_mm = ev.rms_mm;
    f.height_mm = zmax - zmin;
    return f;
  }

  RevolutionFit best;
  if (params.mode == AxisMode::automatic) {
    // Starts: first the eigenvector whose eigenvalue stands apart (log gap), then the other two,
    // since a one-sided scan can swap or mix them.
    const Eigen::Vector3d& ev = pca.eigenvalues;
    const double g12 = std::log(ev[0] / std::max(ev[1], 1e-300));
    const double g23 = std::log(ev[1] / std::max(ev[2], 1e-300));
    const int first = g12 > g23 ? 0 : 2;
    std::vector<Eigen::Vector3d> starts = {pca.vectors.col(first), pca.vectors.col(1), pca.vectors.col(2 - first)};
    // A scan from one side skews the PCA of a squat radome so that no eigenvector lies near the
    // axis; a coarse net of directions (Fibonacci hemisphere, ~20 deg apart) covers that.
    for (int k = 0; k < kNetDirections; ++k) {
      const double zk = 1.0 - (k + 0.5) / kNetDirections;  // upper hemisphere: axis sign is free
      const double ph = k * std::numbers::pi * (3.0 - std::sqrt(5.0));
      const double rk = std::sqrt(std::max(0.0, 1 - zk * zk));
      starts.emplace_back(rk * std::cos(ph), rk * std::sin(ph), zk);
    }
    // Screening: each start gets a few iterations on a small subset (a wrong start converges
    // slowly to a poor fit, a start in the right basin drops to the noise level at once); the
    // winner is the best fit among those whose wide end is the base (a radome's largest radius is
    // at its base; an axis across a hemisphere fits the sphere too but has both ends narrow).
    std::vector<Eigen::Vector3d> few;
    const std::size_t fstride = (pts.size() + kScreenPoints - 1) / kScreenPoints;
    for (std::size_t i = 0; i < pts.size(); i += fstride) few.push_back(pts[i]);
    align_detail::RevolutionOptions screen;
    screen.max_iterations = 10;
    // The fits of the starts are independent: each group runs in parallel, and the winner is
    // chosen in start order (the same choice whatever the thread count).
    std::vector<RevolutionFit> fits(starts.size());
    auto fit_starts = [&](std::size_t lo, std::size_t hi) {
      tbb::parallel_for(lo, hi, [&](std::size_t c) {
        fits[c] = align_detail::fit_revolution(few, starts[c], Eigen::Vector3d::Zero(), screen);
      });
    };
    const auto radome = [](const RevolutionFit& f) { return f.base_to_max_radius >= 0.8; };
    bool have = false;
    double best_score = 1e300;
    fit_starts(0, std::min<std::size_t>(3, starts.size()));
    for (std::size_t c = 0; c < starts.size(); ++c) {
      // The net is only needed when no eigenvector start reached a clean fit: one with a rim, or
      // one whose surface alone fixes the axis (a well-determined tilt: a revolved surface that is
      // not a sphere has one axis, so no other start can fit it as well about another). Without
      // the second case every scan whose rim is not clean (a stand, occlusion, a random pose) paid
      // for 24 more screening fits, the better part of the stage.
      if (c == 3) {
        const bool clean = best.trimmed_rms_mm / std::max(best.mean_radius_mm, 1e-9) < 0.25 * params.max_revolution_rms_ratio;
        const bool decided = clean && radome(best) && best.axis_sigma_rad <= kAmbiguousAxisRad;
        if (best_score < 0.25 * params.max_revolution_rms_ratio || decided) break;
        fit_starts(3, starts.size());
      }
      const RevolutionFit& fit = fits[c];
      // A clean planar rim perpendicular to the axis (rim_points > 0) decides between axes that fit
      // a near-spherical dome equally well (every axis through a sphere's centre does).
      const double score = fit.trimmed_rms_mm / std::max(fit.mean_radius_mm, 1e-9) + (radome(fit) ? 0.0 : 1.0) +
                           (fit.rim_points > 0 ? 0.0 : 0.5 * params.max_revolution_rms_ratio);
      log::debug("align: start {}: axis {} rms {:.4g} mm, base/max radius {:.3f}, rim {}", c, vec_text(fit.axis),
                 fit.rms_mm, fit.base_to_max_radius, fit.rim_points);
      if (!have || score < best_score) {
        best = fit;
        best_score = score;
        have = true;
      }
    }
    best = align_detail::fit_revolution(pts, best.axis, best.origin);
    double ratio = best.trimmed_rms_mm / std::max(best.mean_radius_mm, 1e-9);
    // A revolved surface whose axis the surface leaves undecided: the rim decides. (A surface that
    // is not revolved is rejected below whatever its rim: a rim axis never fits better.)
    if (ratio <= params.max_revolution_rms_ratio) {
      const align_detail::Sphere sphere = align_detail::fit_sphere(pts);
      log::debug("align: surface fit rms {:.4g} mm, axis sigma {:.3g} deg; sphere fit rms {:.4g} mm", best.rms_mm,
                 best.axis_sigma_rad * 180 / std::numbers::pi, sphere.rms_mm);
      if (best.axis_sigma_rad > kAmbiguousAxisRad || sphere.rms_mm <= kSphereLike * best.rms_mm) {
        best = choose_rim_axis(pts, best, sphere);
        ratio = best.trimmed_rms_mm / std::max(best.mean_radius_mm, 1e-9);
      }
    }
    if (ratio > params.max_revolution_rms_ratio)
      fail(fmt::format(
          "is not a surface of revolution: the best revolved fit leaves {:.3g} mm RMS ({:.2f} % of the mean "
          "radius {:.4g} mm; at most {:.2f} % accepted); if the part has a known axis, give it with "
          "--axis x|y|z|\"ax,ay,az\"",
          best.trimmed_rms_mm, 100 * ratio, best.mean_radius_mm, 100 * params.max_revolution_rms_ratio));
  } else {
    Eigen::Vector3d a = params.mode == AxisMode::x   ? Eigen::Vector3d::UnitX()
                        : params.mode == AxisMode::y ? Eigen::Vector3d::UnitY()
                        : params.mode == AxisMode::z ? Eigen::Vector3d::UnitZ()
                                                     : params.given_axis.normalized();
    align_detail::RevolutionOptions o;
    o.fix_direction = true;
    o.orientation_known = true;
    best = align_detail::fit_revolution(pts, a, Eigen::Vector3d::Zero(), o);
  }
  set_frame(f, best.axis, best.origin + pca.centroid, params);
  f.fit_rms_mm = best.rms_mm;
  f.height_mm = best.height;
  log::debug("align: {} axis {} origin {} rms {:.4g} mm", f.method, vec_text(f.axis_scan), vec_text(f.origin_scan),
             f.fit_rms_mm);
  return f;
}

PointCloud to_part_frame(const PointCloud& cloud, const Frame& frame) {
  PointCloud out = cloud;
  transform(out, frame.scan_to_part);
  return out;
}

std::string frame_to_json(const Frame& f) {
  nlohmann::ordered_json j;
  const Eigen::Matrix4d M = f.scan_to_part.matrix();
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({M(r, 0), M(r, 1), M(r, 2), M(r, 3)});
  j["method"] = f.method;
  j["units"] = "mm";
  j["scan_to_part"] = rows;
  j["axis_scan"] = {f.axis_scan.x(), f.axis_scan.y(), f.axis_scan.z()};
  j["origin_scan"] = {f.origin_scan.x(), f.origin_scan.y(), f.origin_scan.z()};
  j["eigenvalues_mm2"] = {f.eigenvalues[0], f.eigenvalues[1], f.eigenvalues[2]};
  j["fit_rms_mm"] = f.fit_rms_mm;
  j["height_mm"] = f.height_mm;
  return j.dump(2) + "\n";
}

}  // namespace cleanpath
