// The outer skin of a hollow shell (issue 17). See outer_skin.hpp for the method and its limits.
#include "cleanpath/align/outer_skin.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <fmt/format.h>

#include "cleanpath/align/base.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/log.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kBinMm = 0.25;              ///< histogram bin of the offsets
constexpr std::size_t kPointsPerCell = 24;   ///< sectors per theta bin: its points / this (1 .. 90)
constexpr int kMaxSectors = 90;
constexpr double kValley = 0.05;             ///< the first peak ends where it falls below this share of its height
constexpr double kSecondPeak = 0.10;         ///< a second sheet's peak: at least this share of the first's
constexpr double kFirstPeakSearchMm = 5.0;   ///< the outer sheet's peak is within this of the envelope
constexpr double kMinCutMm = 2.0;
constexpr std::size_t kFirstAxisPoints = 12000;

constexpr double kBaseBinMm = 2.0;           ///< height bins of the base search
constexpr int kBaseRun = 10;                 ///< consecutive wall-like bins that make the part's base
constexpr int kBaseSectors = 36;
constexpr double kBelowMm = 3.0;             ///< below the base plane by more than this: not the part

/// The base plane's height along the first axis: the lower edge of the lowest run of kBaseRun
/// height bins that look like the part's wall: their points cover at least 80 % of the azimuth
/// sectors the best covered bin covers, and their radii spread (10 to 90 %) by less than
/// max_spread (a stand's plate, a table or a turntable spread far wider; legs cover a few sectors).
/// NaN when there is no such run.
double find_base(const std::vector<double>& z, const std::vector<double>& r, const std::vector<double>& phi,
                 double max_spread) {
  const std::size_t n = z.size();
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  const double z0 = *std::min_element(z.begin(), z.end()), z1 = *std::max_element(z.begin(), z.end());
  const int nb = std::clamp(static_cast<int>(std::ceil((z1 - z0) / kBaseBinMm)) + 1, 1, 100000);
  std::vector<std::vector<double>> radii(static_cast<std::size_t>(nb));
  std::vector<std::uint64_t> occ(static_cast<std::size_t>(nb), 0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto b = static_cast<std::size_t>(std::clamp(static_cast<int>((z[i] - z0) / kBaseBinMm), 0, nb - 1));
    radii[b].push_back(r[i]);
    const int k = std::clamp(static_cast<int>((phi[i] + kPi) / (2 * kPi) * kBaseSectors), 0, kBaseSectors - 1);
    occ[b] |= std::uint64_t{1} << k;
  }
  int best_occ = 0;
  for (const auto o : occ) best_occ = std::max(best_occ, __builtin_popcountll(o));
  std::vector<char> wall(static_cast<std::size_t>(nb), 0);
  for (std::size_t b = 0; b < radii.size(); ++b) {
    auto& v = radii[b];
    if (v.size() < 10 || __builtin_popcountll(occ[b]) < 0.8 * best_occ) continue;
    auto q = [&](double f) {
      auto it = v.begin() + static_cast<std::ptrdiff_t>(f * static_cast<double>(v.size() - 1));
      std::nth_element(v.begin(), it, v.end());
      return *it;
    };
    wall[b] = q(0.9) - q(0.1) <= max_spread;
  }
  for (int b = 0; b + kBaseRun <= nb; ++b) {
    bool run = true;
    for (int k = 0; k < kBaseRun && run; ++k) run = wall[static_cast<std::size_t>(b + k)] != 0;
    if (run) return z0 + b * kBaseBinMm;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

/// A table the part stands on, for the first axis only (issue 26): the largest plane of the points
/// (RANSAC, 1024 deterministic trials over a strided subset, inliers within 2 mm) when it holds at
/// least 8 % of them and the rest lies on one side of it (at most 2 % beyond it). A table as large
/// as the part pulls the first revolution fit off the axis (a von Karman on a 60 mm ring and a table
/// 1.6 R across fitted an axis 40 deg off). Returns the points without the plane and what lies
/// beyond it, or the points unchanged.
PointCloud without_table(const PointCloud& few) {
  const std::size_t n = few.size();
  if (n < 100) return few;
  constexpr double kTol = 2.0;
  std::uint64_t state = 0x9e3779b97f4a7c15ULL;
  auto next = [&]() {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<std::size_t>((state >> 33) % n);
  };
  Eigen::Vector3d best_n = Eigen::Vector3d::UnitZ();
  double best_d = 0;
  std::size_t best = 0;
  for (int trial = 0; trial < 1024; ++trial) {
    const Eigen::Vector3d a = few.positions[next()].cast<double>(), b = few.positions[next()].cast<double>(),
                          c = few.positions[next()].cast<double>();
    Eigen::Vector3d nn = (b - a).cross(c - a);
    if (nn.norm() < 1e-6) continue;
    nn.normalize();
    const double d = nn.dot(a);
    std::size_t in = 0;
    for (std::size_t i = 0; i < n; i += 4) in += std::abs(nn.dot(few.positions[i].cast<double>()) - d) <= kTol;
    if (in > best) best = in, best_n = nn, best_d = d;
  }
  std::size_t in = 0, pos = 0, neg = 0;
  for (const Eigen::Vector3f& p : few.positions) {
    const double e = best_n.dot(p.cast<double>()) - best_d;
    if (std::abs(e) <= kTol) ++in;
    else (e > 0 ? pos : neg)++;
  }
  log::debug("outer skin: the largest plane holds {} of {} points, {} / {} on its sides", in, n, pos, neg);
  if (static_cast<double>(in) < 0.08 * static_cast<double>(n)) return few;
  const double side = pos >= neg ? 1.0 : -1.0;
  if (static_cast<double>(std::min(pos, neg)) > 0.02 * static_cast<double>(n)) return few;
  PointCloud out;
  for (const Eigen::Vector3f& p : few.positions)
    if (side * (best_n.dot(p.cast<double>()) - best_d) > kTol) out.positions.push_back(p);
  log::debug("outer skin: a plane of {} of {} points with the rest on one side (a table?) left out of the first axis",
             in, n);
  return out;
}

}  // namespace

OuterSkinMode parse_outer_skin_mode(const std::string& name) {
  if (name == "auto" || name == "automatic") return OuterSkinMode::automatic;
  if (name == "on" || name == "true") return OuterSkinMode::on;
  if (name == "off" || name == "false") return OuterSkinMode::off;
  fail("outer_skin: unknown value '" + name + "' (expected auto, on or off)");
}

std::string outer_skin_mode_name(OuterSkinMode mode) {
  switch (mode) {
    case OuterSkinMode::automatic: return "auto";
    case OuterSkinMode::on: return "on";
    case OuterSkinMode::off: return "off";
  }
  return "?";
}

void validate(const OuterSkinParams& p) {
  if (!(p.max_wall_mm > 0 && p.max_wall_mm <= 1000))
    fail(fmt::format("outer_skin: max_wall_mm must be in (0, 1000] mm, got {}", p.max_wall_mm));
  if (!(p.min_second_sheet > 0 && p.min_second_sheet < 1))
    fail(fmt::format("outer_skin: min_second_sheet must be in (0, 1), got {}", p.min_second_sheet));
  if (!(p.cell_mm >= 1 && p.cell_mm <= 100)) fail(fmt::format("outer_skin: cell_mm must be in [1, 100] mm, got {}", p.cell_mm));
}

std::string OuterSkinResult::summary() const {
  if (!applied)
    return second_sheet ? "outer skin: a second sheet found but not removed"
                        : "outer skin: one sheet (no second sheet within the wall limit), nothing removed";
  std::string s = fmt::format("outer skin: {} of {} points removed ({} inside the outer skin, {} below the base plane; "
                              "~{:.3f} m2)",
                              removed_inside + removed_below, points_in, removed_inside, removed_below, removed_area_m2);
  if (second_sheet) s += fmt::format(", wall {:.1f} mm (cut at {:.1f} mm)", wall_mm, cut_mm);
  else if (removed_inside > 0) s += fmt::format(", no second sheet (cut at {:.1f} mm)", cut_mm);
  return s;
}

OuterSkinResult extract_outer_skin(const PointCloud& cloud, const OuterSkinParams& params, const AlignParams& align_params) {
  validate(params);
  const auto t0 = std::chrono::steady_clock::now();
  OuterSkinResult res;
  res.points_in = cloud.size();
  auto done = [&](OuterSkinResult& r) -> OuterSkinResult {
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return std::move(r);
  };
  if (params.mode == OuterSkinMode::off) {
    res.cloud = cloud;
    return done(res);
  }
  // A first axis on everything: two sheets a wall apart fit a revolution to about half the wall.
  AlignParams ap = align_params;
  ap.max_revolution_rms_ratio = std::max(ap.max_revolution_rms_ratio, 0.25);
  if (ap.mode == AxisMode::paper) ap.mode = AxisMode::automatic;
  // On a strided subset of at most kFirstAxisPoints (the axis is needed to a fraction of a degree).
  PointCloud few;
  const std::size_t stride = (cloud.size() + kFirstAxisPoints - 1) / kFirstAxisPoints;
  for (std::size_t i = 0; i < cloud.size(); i += stride) few.positions.push_back(cloud.positions[i]);
  Frame frame;
  try {
    frame = align(without_table(few), ap);
  } catch (const Error& e) {
    if (params.mode == OuterSkinMode::on) throw;
    log::debug("outer skin: no first axis ({}); the cloud passes unchanged", e.message());
    res.cloud = cloud;
    return done(res);
  }

  // Meridian coordinates about the base centre: r, z in the half plane, azimuth phi; z from the
  // base plane the wall's lowest run of heights shows (find_base), not the fit's lowest points
  // (which a stand or table below the rim would be).
  const std::size_t n = cloud.size();
  std::vector<double> r(n), z(n), phi(n), rho(n), theta(n);
  auto meridian = [&](const Frame& f) {
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d q = f.scan_to_part * cloud.positions[i].cast<double>();
      r[i] = std::hypot(q.x(), q.y());
      z[i] = q.z();
      phi[i] = std::atan2(q.y(), q.x());
    }
    // The rim where the skin ends, walking down from the middle (align/base.hpp): a fixture ring
    // under the rim looks like the wall to the run of wall-like bins (which then stops at its foot).
    BaseParams bp;
    bp.outer_envelope = true;
    bp.min_face_spread_mm = params.max_wall_mm + 5;
    const BaseFit rim = fit_base(z, r, phi, bp);
    return rim.found ? rim.rim_z : find_base(z, r, phi, params.max_wall_mm + 5);
  };
  double zb = meridian(frame);
  auto count_below = [&](double base) {
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i) k += z[i] < base - kBelowMm;
    return k;
  };
  const std::size_t min_stand = std::max<std::size_t>(20, n / 100);
  if (std::isfinite(zb) && count_below(zb) >= min_stand && count_below(zb) < n / 2) {
    // Much below the base (a stand, a table): the first axis again without it.
    PointCloud above;
    std::size_t m = 0;
    for (std::size_t i = 0; i < n; ++i) m += z[i] >= zb - kBelowMm;
    const std::size_t st = (m + kFirstAxisPoints - 1) / kFirstAxisPoints;
    for (std::size_t i = 0, k = 0; i < n; ++i)
      if (z[i] >= zb - kBelowMm && k++ % st == 0) above.positions.push_back(cloud.positions[i]);
    try {
      const Frame again = align(above, ap);
      frame = again;
      zb = meridian(frame);
    } catch (const Error& e) {
      log::debug("outer skin: no axis without the points below the base ({}); the first one stays", e.message());
      zb = meridian(frame);
    }
  }
  if (!std::isfinite(zb)) zb = 0;  // the fit's own base plane
  double rho_max = 0;
  for (std::size_t i = 0; i < n; ++i) {
    z[i] -= zb;
    rho[i] = std::hypot(r[i], z[i]);
    theta[i] = std::atan2(z[i], r[i]);  // [-pi/2, pi/2]
    rho_max = std::max(rho_max, rho[i]);
  }
  const double dtheta = params.cell_mm / std::max(rho_max, 1.0);
  const int nt = std::max(1, static_cast<int>(std::ceil(kPi / dtheta)));
  auto tbin = [&](double th) { return std::clamp(static_cast<int>((th + 0.5 * kPi) / dtheta), 0, nt - 1); };
  std::vector<std::size_t> bin_count(static_cast<std::size_t>(nt), 0);
  for (std::size_t i = 0; i < n; ++i) ++bin_count[static_cast<std::size_t>(tbin(theta[i]))];
  std::vector<int> sectors(static_cast<std::size_t>(nt));
  std::vector<std::size_t> first_cell(static_cast<std::size_t>(nt) + 1, 0);
  for (int b = 0; b < nt; ++b) {
    const auto bb = static_cast<std::size_t>(b);
    sectors[bb] = std::clamp(static_cast<int>(bin_count[bb] / kPointsPerCell), 1, kMaxSectors);
    first_cell[bb + 1] = first_cell[bb] + static_cast<std::size_t>(sectors[bb]);
  }
  auto cell_of = [&](int b, double ph) {
    const auto bb = static_cast<std::size_t>(b);
    const int k = std::clamp(static_cast<int>((ph + kPi) / (2 * kPi) * sectors[bb]), 0, sectors[bb] - 1);
    return first_cell[bb] + static_cast<std::size_t>(k);
  };
  // Envelope vertex per cell: the second-farthest point (one stray point does not lift it).
  constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
  const std::size_t ncell = first_cell.back();
  std::vector<std::size_t> best(ncell, kNone), second(ncell, kNone), cell(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t c = cell_of(tbin(theta[i]), phi[i]);
    cell[i] = c;
    if (best[c] == kNone || rho[i] > rho[best[c]]) {
      second[c] = best[c];
      best[c] = i;
    } else if (second[c] == kNone || rho[i] > rho[second[c]]) {
      second[c] = i;
    }
  }
  auto vertex = [&](std::size_t c) { return second[c] != kNone ? second[c] : best[c]; };

  // Offsets inward from the chords of the envelope from the point's cell to its two theta
  // neighbours, the larger (a chord to a vertex on the rim face below would take the rim face
  // for the outer skin; the other chord does not).
  std::vector<double> d(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t v0 = vertex(cell[i]);
    const int b = tbin(theta[i]);
    const Eigen::Vector2d p(r[i], z[i]), a(r[v0], z[v0]);
    bool any = false;
    double off = -1e300;
    for (const int nb : {b - 1, b + 1}) {
      if (nb < 0 || nb >= nt) continue;
      const std::size_t v1 = vertex(cell_of(nb, phi[i]));
      if (v1 == kNone) continue;
      const Eigen::Vector2d e = Eigen::Vector2d(r[v1], z[v1]) - a;
      if (e.norm() < 1e-9) continue;
      const Eigen::Vector2d t = e.normalized();
      Eigen::Vector2d nn(t.y(), -t.x());
      if (nn.dot(a) < 0) nn = -nn;  // outward: away from the base centre
      off = std::max(off, nn.dot(a - p));
      any = true;
    }
    d[i] = any ? off : rho[v0] - rho[i];
  }

  // The histogram of the offsets: the outer sheet's peak at 0, a second sheet's beyond a valley.
  const int nb = std::max(8, static_cast<int>(std::ceil(params.max_wall_mm / kBinMm)));
  std::vector<double> h(static_cast<std::size_t>(nb), 0.0), hs(h.size(), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (d[i] >= params.max_wall_mm) continue;
    h[static_cast<std::size_t>(std::clamp(static_cast<int>(std::max(d[i], 0.0) / kBinMm), 0, nb - 1))] += 1;
  }
  for (int k = 0; k < nb; ++k) {  // 5-bin box filter
    double s = 0;
    int m = 0;
    for (int j = std::max(0, k - 2); j <= std::min(nb - 1, k + 2); ++j) s += h[static_cast<std::size_t>(j)], ++m;
    hs[static_cast<std::size_t>(k)] = s / m;
  }
  const int search = std::min(nb, static_cast<int>(kFirstPeakSearchMm / kBinMm) + 1);
  const int k0 = static_cast<int>(std::max_element(hs.begin(), hs.begin() + search) - hs.begin());
  const double peak0 = hs[static_cast<std::size_t>(k0)];
  int kv = k0;
  while (kv < nb && hs[static_cast<std::size_t>(kv)] >= kValley * peak0) ++kv;
  int k2 = -1;
  double beyond = 0;
  for (int k = kv; k < nb; ++k) {
    beyond += h[static_cast<std::size_t>(k)];
    if (k2 < 0 || hs[static_cast<std::size_t>(k)] > hs[static_cast<std::size_t>(k2)]) k2 = k;
  }
  res.second_sheet = k2 >= 0 && hs[static_cast<std::size_t>(k2)] >= kSecondPeak * peak0 &&
                     beyond >= params.min_second_sheet * static_cast<double>(n);
  double cut = std::max(kMinCutMm, kv * kBinMm);
  if (res.second_sheet) {
    // The middle of the gap: from the valley to where the second peak rises to a quarter of its height.
    int kr = kv;
    while (kr < k2 && hs[static_cast<std::size_t>(kr)] < 0.25 * hs[static_cast<std::size_t>(k2)]) ++kr;
    cut = std::max(cut, 0.5 * (kv + kr) * kBinMm);
  }
  res.cut_mm = cut;
  log::debug("outer skin: {} theta bins of {:.3g} deg, {} cells; offsets: first peak {:.2f} mm, valley {:.2f} mm, "
             "second peak {:.2f} mm ({:.0f} points beyond the valley), cut {:.2f} mm",
             nt, dtheta * 180 / kPi, ncell, k0 * kBinMm, kv * kBinMm, k2 * kBinMm, beyond, cut);

  // Below the base plane: a stand, a table, a turntable (with a second sheet, below the cut).
  const double below = res.second_sheet ? std::max(kBelowMm, cut) : kBelowMm;
  std::size_t n_below = 0;
  for (std::size_t i = 0; i < n; ++i) n_below += z[i] < -below;
  const bool stand = n_below >= min_stand && n_below < n / 2;
  const bool inside = params.mode == OuterSkinMode::on || res.second_sheet;
  res.applied = inside || stand;
  if (!res.applied) {
    res.cloud = cloud;
    return done(res);
  }
  // The rim face: within `cut` of the base plane, the chords from the rim's outer corner may run
  // across the face; there a point's radial offset from the outermost points of its azimuth sector
  // in that band decides too (a base wall sloped up to ~22 deg moves the outer skin inward by at
  // most 0.4 cut over the band: it stays).
  {
    std::size_t in_band = 0;
    for (std::size_t i = 0; i < n; ++i) in_band += std::abs(z[i]) <= cut;
    const int ns = std::clamp(static_cast<int>(in_band / kPointsPerCell), 1, kMaxSectors);
    std::vector<double> r1(static_cast<std::size_t>(ns), -1.0), r2(static_cast<std::size_t>(ns), -1.0);
    auto sec = [&](std::size_t i) {
      return static_cast<std::size_t>(std::clamp(static_cast<int>((phi[i] + kPi) / (2 * kPi) * ns), 0, ns - 1));
    };
    for (std::size_t i = 0; i < n; ++i) {
      if (std::abs(z[i]) > cut) continue;
      const std::size_t k = sec(i);
      if (r[i] > r1[k]) r2[k] = r1[k], r1[k] = r[i];
      else if (r[i] > r2[k]) r2[k] = r[i];
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (std::abs(z[i]) > cut) continue;
      const std::size_t k = sec(i);
      const double edge = r2[k] >= 0 ? r2[k] : r1[k];
      d[i] = std::max(d[i], edge - r[i]);
    }
  }
  std::vector<std::uint8_t> keep(n, 1);
  std::vector<double> second_offsets;
  // More than half the points below the base plane: the plane cut the part, not a stand under it
  // (a CAD nose cone with outer_skin on lost 96 % of itself so): they stay, for the base step and
  // the pipeline's removed-area check to judge.
  const bool cut_below = n_below < n / 2;
  for (std::size_t i = 0; i < n; ++i) {
    if (cut_below && z[i] < -below) {
      keep[i] = 0;
      ++res.removed_below;
      res.below_points.push_back(cloud.positions[i]);
    } else if (inside && d[i] > cut) {
      keep[i] = 0;
      ++res.removed_inside;
      if (d[i] <= params.max_wall_mm && z[i] > 2 * cut) second_offsets.push_back(d[i]);
    }
  }
  if (res.second_sheet && !second_offsets.empty()) {
    auto mid = second_offsets.begin() + static_cast<std::ptrdiff_t>(second_offsets.size() / 2);
    std::nth_element(second_offsets.begin(), mid, second_offsets.end());
    res.wall_mm = *mid;
  }
  // The outer skin's area from the envelope (per theta bin the median vertex, revolved), and the
  // removed area at the kept points' density.
  {
    std::vector<Eigen::Vector2d> prof;
    for (int b = 0; b < nt; ++b) {
      std::vector<double> rs, zs;
      for (std::size_t c = first_cell[static_cast<std::size_t>(b)]; c < first_cell[static_cast<std::size_t>(b) + 1]; ++c) {
        const std::size_t v = vertex(c);
        if (v == kNone || z[v] < -below) continue;
        rs.push_back(r[v]);
        zs.push_back(z[v]);
      }
      if (rs.empty()) continue;
      std::nth_element(rs.begin(), rs.begin() + static_cast<std::ptrdiff_t>(rs.size() / 2), rs.end());
      std::nth_element(zs.begin(), zs.begin() + static_cast<std::ptrdiff_t>(zs.size() / 2), zs.end());
      prof.emplace_back(rs[rs.size() / 2], zs[zs.size() / 2]);
    }
    double area = 0;
    for (std::size_t k = 1; k < prof.size(); ++k)
      area += kPi * (prof[k].x() + prof[k - 1].x()) * (prof[k] - prof[k - 1]).norm();
    const double kept = static_cast<double>(n - res.removed_inside - res.removed_below);
    if (kept > 0) res.removed_area_m2 = area * 1e-6 * static_cast<double>(res.removed_inside + res.removed_below) / kept;
  }
  res.cloud = cloud;
  res.cloud.filter(keep);
  log::debug("{}", res.summary());
  return done(res);
}

}  // namespace cleanpath
