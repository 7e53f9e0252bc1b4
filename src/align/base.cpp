// The base rim from the skin alone (issue 26). See align/base.hpp for the method and its limits.
#include "cleanpath/align/base.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <utility>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/log.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kSectors = 36;  // also in BaseFit::summary
constexpr int kHistory = 8;             ///< kept bins the prediction and references look back on
constexpr double kMinOccupancy = 0.5;   ///< of the reference bins' sectors
constexpr double kMinCount = 0.3;       ///< of the reference bins' points
constexpr double kSpreadFactor = 3.0;   ///< a bin whose radii spread wider than 3x (+3 mm) is a face
constexpr double kSpreadSlackMm = 3.0;
constexpr int kStopRun = 2;             ///< bins in a row that do not continue the skin end it
constexpr std::size_t kMinPoints = 200;

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::ptrdiff_t>(std::llround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

int sector_of(double a) {
  return std::clamp(static_cast<int>((a + kPi) / (2 * kPi) * kSectors), 0, kSectors - 1);
}

/// One height bin of the walk. Radii are judged per azimuth sector: an axis a few mm off (the
/// outer-skin step's first axis, fitted with a table in the scan) moves each sector's radius by up
/// to that much, which would hide a fixture ring's step in a whole-bin spread.
struct Bin {
  std::vector<std::pair<int, double>> pts;  // (sector, radius)
  unsigned long long sectors = 0;
  double median = 0, spread = 0;            // median of the sector medians; median within-sector IQR
  std::array<double, kSectors> sector_median{};
  std::size_t count() const { return pts.size(); }
  int occupancy() const { return __builtin_popcountll(sectors); }
  /// outer: each sector's outermost radius stands for it (two sheets a wall apart: the outer skin)
  /// and the spread is the whole bin's interquartile range (the wall between the sheets).
  void summarise(bool outer) {
    std::array<std::vector<double>, kSectors> by;
    for (const auto& [sct, rr] : pts) by[static_cast<std::size_t>(sct)].push_back(rr);
    std::vector<double> meds, iqrs, all;
    for (int k = 0; k < kSectors; ++k) {
      auto& v = by[static_cast<std::size_t>(k)];
      sector_median[static_cast<std::size_t>(k)] = std::numeric_limits<double>::quiet_NaN();
      if (v.empty()) continue;
      all.insert(all.end(), v.begin(), v.end());
      sector_median[static_cast<std::size_t>(k)] = outer ? *std::max_element(v.begin(), v.end()) : quantile(v, 0.5);
      meds.push_back(sector_median[static_cast<std::size_t>(k)]);
      if (v.size() >= 3) iqrs.push_back(quantile(v, 0.75) - quantile(v, 0.25));
    }
    median = quantile(meds, 0.5);
    spread = iqrs.empty() || outer ? quantile(all, 0.75) - quantile(all, 0.25) : quantile(iqrs, 0.5);
  }
};

/// What the walk kept: bin index, centre height, median radius, spread, count, occupancy, and
/// each sector's median radius.
struct Kept {
  int bin;
  double z, median, spread;
  std::size_t count;
  int occupancy;
  std::array<double, kSectors> sector_median;
};

/// The line through the last kept bins' (z, median radius), evaluated at z.
double predict_radius(const std::vector<Kept>& kept, double z) {
  const std::size_t m = std::min<std::size_t>(kept.size(), kHistory);
  if (m == 1) return kept.back().median;
  double sz = 0, sr = 0, szz = 0, szr = 0;
  for (std::size_t k = kept.size() - m; k < kept.size(); ++k) {
    sz += kept[k].z, sr += kept[k].median, szz += kept[k].z * kept[k].z, szr += kept[k].z * kept[k].median;
  }
  const double md = static_cast<double>(m), den = md * szz - sz * sz;
  if (std::abs(den) < 1e-12) return sr / md;
  const double slope = (md * szr - sz * sr) / den;
  return (sr - slope * sz) / md + slope * z;
}

/// The height bins of the walk over the first nw points, from z_lo, b mm each.
std::vector<Bin> height_bins(const std::vector<double>& z, const std::vector<double>& r, const std::vector<double>& phi,
                             std::size_t nw, double z_lo, double b, int nb, bool outer) {
  std::vector<Bin> bins(static_cast<std::size_t>(nb));
  for (std::size_t i = 0; i < nw; ++i) {
    if (z[i] > z_lo + nb * b) continue;
    const int k = std::clamp(static_cast<int>((z[i] - z_lo) / b), 0, nb - 1);
    Bin& bin = bins[static_cast<std::size_t>(k)];
    const int sct = sector_of(phi[i]);
    bin.pts.emplace_back(sct, r[i]);
    bin.sectors |= 1ULL << sct;
  }
  for (Bin& bin : bins)
    if (!bin.pts.empty()) bin.summarise(outer);
  return bins;
}

/// The walk down from the top bin (the median height) while each bin continues the skin (base.hpp).
struct Walk {
  std::vector<Kept> kept;
  double noise = 0;  ///< the wall's radial noise sigma, from the within-sector spread of the last kept bins
  std::string stop = "the lowest point";
};
Walk walk_down(const std::vector<Bin>& bins, double z_lo, double b, double min_face_spread_mm) {
  Walk w;
  std::vector<Kept>& kept = w.kept;
  int failed = 0;
  auto median_of = [&](auto field) {
    std::vector<double> v;
    for (std::size_t k = kept.size() - std::min<std::size_t>(kept.size(), kHistory); k < kept.size(); ++k)
      v.push_back(field(kept[k]));
    return quantile(v, 0.5);
  };
  const int nb = static_cast<int>(bins.size());
  for (int k = nb - 1; k >= 0; --k) {
    const Bin& bin = bins[static_cast<std::size_t>(k)];
    const double zc = z_lo + (k + 0.5) * b;
    if (kept.empty()) {
      if (bin.count() >= 10) kept.push_back({k, zc, bin.median, bin.spread, bin.count(), bin.occupancy(), bin.sector_median});
      continue;
    }
    const double ref_count = median_of([](const Kept& q) { return static_cast<double>(q.count); });
    const double ref_occ = median_of([](const Kept& q) { return static_cast<double>(q.occupancy); });
    const double ref_spread = median_of([](const Kept& q) { return q.spread; });
    w.noise = ref_spread / 1.349;  // the interquartile range of a normal distribution: 1.349 sigma (within a sector)
    const double pred = predict_radius(kept, zc);
    const double tol = std::max({2.0, 0.01 * pred, 4 * w.noise});
    std::string why;
    if (static_cast<double>(bin.count()) < kMinCount * ref_count || bin.occupancy() < kMinOccupancy * ref_occ)
      why = "the skin ends";
    else if (bin.spread > std::max(kSpreadFactor * ref_spread + kSpreadSlackMm, min_face_spread_mm))
      why = "a horizontal face (a table, a plate?)";
    else if (std::abs(bin.median - pred) > tol)
      why = bin.median > pred ? "a step out to a wider surface (a fixture ring?)" : "a step in to a narrower surface (a post?)";
    if (why.empty()) {
      kept.push_back({k, zc, bin.median, bin.spread, bin.count(), bin.occupancy(), bin.sector_median});
      failed = 0;
      continue;
    }
    log::debug("base: bin {} (z {:.2f}) stops the skin: {} (count {} / {:.0f}, sectors {} / {:.0f}, median {:.2f} / {:.2f} "
               "+- {:.2f}, spread {:.2f} / {:.2f})", k, zc, why, bin.count(), ref_count, bin.occupancy(), ref_occ,
               bin.median, pred, tol, bin.spread, ref_spread);
    if (failed == 0) w.stop = why;
    if (++failed >= kStopRun) break;
  }
  if (failed < kStopRun) w.stop = "the lowest point";
  return w;
}

/// Each sector's offset from the bins' median radius over the last kept bins (an axis slightly off).
std::array<double, kSectors> sector_offsets(const std::vector<Kept>& kept) {
  std::array<double, kSectors> offset{};
  for (int sct = 0; sct < kSectors; ++sct) {
    std::vector<double> d;
    for (std::size_t k = kept.size() - std::min<std::size_t>(kept.size(), kHistory); k < kept.size(); ++k) {
      const double m = kept[k].sector_median[static_cast<std::size_t>(sct)];
      if (std::isfinite(m)) d.push_back(m - kept[k].median);
    }
    offset[static_cast<std::size_t>(sct)] = quantile(d, 0.5);
  }
  return offset;
}

/// Per sector, where its skin ends: down its points on the wall (within tol of wall_radius) from
/// the last kept bin while each next lower one is within 2 bins of the one above (the outlier
/// removal thins the skin towards its edge, which the bins' counts take for its end; a flying
/// pixel under the rim is farther). Infinity for a sector with no skin at the last kept bin.
template <class WallRadius>
std::vector<double> rim_per_sector(const std::vector<double>& z, const std::vector<double>& r, const std::vector<double>& phi,
                                   const WallRadius& wall_radius, double z_bottom, double b, double tol) {
  std::vector<std::vector<double>> wall(kSectors);
  for (std::size_t i = 0; i < z.size(); ++i) {
    if (z[i] > z_bottom + 2 * b) continue;
    if (std::abs(r[i] - wall_radius(std::max(z[i], z_bottom), phi[i])) > tol) continue;
    wall[static_cast<std::size_t>(sector_of(phi[i]))].push_back(z[i]);
  }
  std::vector<double> sector_min(kSectors, std::numeric_limits<double>::infinity());
  for (int sct = 0; sct < kSectors; ++sct) {
    std::vector<double>& w = wall[static_cast<std::size_t>(sct)];
    std::sort(w.begin(), w.end(), std::greater<>());
    if (w.empty() || w.front() < z_bottom) continue;  // no skin of this sector at the last kept bin
    double low = w.front();
    for (double v : w) {
      if (low - v > 2 * b) break;
      low = v;
    }
    sector_min[static_cast<std::size_t>(sct)] = low;
  }
  return sector_min;
}

/// The rim plane's tilt (deg): z = a + b cos phi + c sin phi over the sectors' rim heights (at least
/// 6, spanning enough azimuth to fix the plane; 0 otherwise), against the plane across the axis.
double rim_tilt_deg(const std::vector<double>& heights, const std::vector<int>& which, double radius) {
  if (heights.size() < 6) return 0;
  Eigen::MatrixXd A(static_cast<Eigen::Index>(heights.size()), 3);
  Eigen::VectorXd y(static_cast<Eigen::Index>(heights.size()));
  for (std::size_t k = 0; k < heights.size(); ++k) {
    const double phi = -kPi + (which[k] + 0.5) * 2 * kPi / kSectors;
    A.row(static_cast<Eigen::Index>(k)) << 1.0, std::cos(phi), std::sin(phi);
    y(static_cast<Eigen::Index>(k)) = heights[k];
  }
  const Eigen::Matrix3d AtA = A.transpose() * A;
  if (!(std::abs(AtA.determinant()) > 1e-9 * std::pow(static_cast<double>(heights.size()), 3))) return 0;
  const Eigen::Vector3d c = AtA.ldlt().solve(A.transpose() * y);
  return std::atan2(std::hypot(c(1), c(2)), std::max(radius, 1.0)) * 180 / kPi;
}

}  // namespace

BaseFit fit_base(const PointCloud& cloud, const BaseParams& params, const std::vector<Eigen::Vector3f>& extra) {
  const std::size_t n = cloud.size() + extra.size();
  std::vector<double> z(n), r(n), phi(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = i < cloud.size() ? cloud.positions[i] : extra[i - cloud.size()];
    z[i] = p.z();
    r[i] = std::hypot(static_cast<double>(p.x()), static_cast<double>(p.y()));
    phi[i] = std::atan2(static_cast<double>(p.y()), static_cast<double>(p.x()));
  }
  return fit_base(z, r, phi, params, cloud.size());
}

BaseFit fit_base(const std::vector<double>& z, const std::vector<double>& r, const std::vector<double>& phi,
                 const BaseParams& params, std::size_t n_walk) {
  if (!(params.below_mm >= 0) || !std::isfinite(params.below_mm))
    fail(fmt::format("base: below_mm must be >= 0 mm, got {}", params.below_mm));
  BaseFit fit;
  const std::size_t n = z.size();
  const std::size_t nw = std::min(n_walk, n);  // the walk's points; the rest join the rim's descent only
  fit.keep.assign(n, 1);
  if (nw < kMinPoints) return fit;
  const std::vector<double> zw(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(nw));
  const double z_lo = *std::min_element(zw.begin(), zw.end());
  const double z_mid = quantile(zw, 0.5);
  if (!(z_mid > z_lo)) return fit;

  // The bin: about 4 points per sector per bin in the lower half (the walk's range).
  std::size_t n_lower = 0;
  for (double v : zw) n_lower += v <= z_mid;
  const double per_mm = static_cast<double>(n_lower) / (z_mid - z_lo);
  const double b = std::clamp(4.0 * kSectors / std::max(per_mm, 1e-9), 0.5, 4.0);
  fit.bin_mm = b;
  const int nb = std::clamp(static_cast<int>(std::ceil((z_mid - z_lo) / b)) + 1, 2, 200000);
  const std::vector<Bin> bins = height_bins(z, r, phi, nw, z_lo, b, nb, params.outer_envelope);
  const Walk walk = walk_down(bins, z_lo, b, params.min_face_spread_mm);
  fit.stop = walk.stop;
  const std::vector<Kept>& kept = walk.kept;
  const double noise = walk.noise;
  if (kept.size() < 3) return fit;
  log::debug("base: the walk kept {} bins of {:.2f} mm from z {:.2f} down to {:.2f} (lowest point {:.2f})", kept.size(), b,
             kept.front().z, kept.back().z, z_lo);

  // The rim: the median over the sectors of where each sector's skin ends.
  const Kept& last = kept.back();
  const double z_bottom = z_lo + last.bin * b;
  const double tol = std::max({2.0, 0.01 * last.median, 4 * noise});
  const std::array<double, kSectors> offset = sector_offsets(kept);
  const auto wall_radius = [&](double zq, double ph) {
    return predict_radius(kept, zq) + offset[static_cast<std::size_t>(sector_of(ph))];
  };
  const std::vector<double> sector_min = rim_per_sector(z, r, phi, wall_radius, z_bottom, b, tol);
  std::vector<double> heights;
  std::vector<int> which;
  for (int sct = 0; sct < kSectors; ++sct)
    if (std::isfinite(sector_min[static_cast<std::size_t>(sct)])) {
      heights.push_back(sector_min[static_cast<std::size_t>(sct)]);
      which.push_back(sct);
    }
  if (heights.empty()) return fit;
  fit.found = true;
  fit.sectors = static_cast<int>(heights.size());
  fit.rim_z = quantile(heights, 0.5);
  fit.rim_radius_mm = last.median;
  fit.noise_mm = noise;
  fit.tilt_deg = rim_tilt_deg(heights, which, last.median);

  // Below the rim: not the part. In the rim band, points off the wall (a fixture's top face, the
  // rim face left of a hollow shell, flying pixels) are not the skin either.
  fit.below_mm = params.below_mm > 0 ? params.below_mm : std::max(0.5 * b, 1.0 + 3 * noise);
  const double cut = fit.rim_z - fit.below_mm, band_top = std::max(fit.rim_z, z_bottom) + 2 * b;
  fit.band_top_z = band_top;
  // Beside the part: farther out than the 45 deg cone up from the rim (z - r below the rim's), where
  // the surface model's meridian graph (t = (z - r) / sqrt 2 growing from the rim) has no part and
  // where outliers would be the lowest knots of its profile (5 % box outliers beside a dome lifted
  // its model's base 8 mm off the rim: the bottom band 60 % covered on the true surface).
  const double t_rim = fit.rim_z - fit.rim_radius_mm - fit.below_mm - tol;
  // Off the wall in the rim band: by more than its noise (a fixture's top face a few mm out, kept,
  // bent the model's normal at the rim as the outliers did: the bottom band 97.6 % covered).
  const double tol_band = std::max(1.0, 4 * noise);
  for (std::size_t i = 0; i < n; ++i) {
    const bool below = z[i] < cut;
    const bool off_wall = !below && z[i] < band_top && std::abs(r[i] - wall_radius(std::max(z[i], fit.rim_z), phi[i])) > tol_band;
    const bool beside = z[i] - r[i] < t_rim;
    if (!below && !off_wall && !beside) continue;
    fit.keep[i] = 0;
    if (i >= nw) continue;  // an extra point: marked, not counted
    ++fit.removed;
    fit.removed_depth_mm = std::max(fit.removed_depth_mm, fit.rim_z - z[i]);
    fit.removed_max_radius_mm = std::max(fit.removed_max_radius_mm, r[i]);
  }
  return fit;
}

std::string BaseFit::summary() const {
  if (!found) return "base: no rim found (the part frame's base stays)";
  std::string s = fmt::format("base: the rim (radius {:.1f} mm, {} of {} sectors, plane tilt {:.2f} deg) is {:+.2f} mm from the "
                              "first base estimate", rim_radius_mm, sectors, 36, tilt_deg, rim_z);
  if (restored > 0) s += fmt::format("; {} points the outlier removal dropped at the rim taken back", restored);
  if (removed == 0) return s + "; nothing below it";
  return s + fmt::format("; {} points below it or off the wall at it removed as not the part (outliers, a fixture, a "
                         "table: down to {:.0f} mm below the rim, out to {:.0f} mm from the axis; the skin stops at {})",
                         removed, removed_depth_mm, removed_max_radius_mm, stop);
}

void move_origin_to_rim(Frame& frame, const BaseFit& base) {
  if (base.rim_z == 0) return;
  Eigen::Isometry3d shift = Eigen::Isometry3d::Identity();
  shift.translation() = Eigen::Vector3d(0, 0, -base.rim_z);
  frame.scan_to_part = shift * frame.scan_to_part;
  frame.origin_scan += frame.axis_scan * base.rim_z;
  frame.height_mm = std::max(0.0, frame.height_mm - base.rim_z);
}

}  // namespace cleanpath
