// Height layers and the measured meridian profile (see segment/layers.hpp).
#include "cleanpath/segment/layers.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Most profile bins (a cloud with a far outlier would otherwise ask for billions).
constexpr std::size_t kMaxBins = 1u << 20;

// Index i of the segment [v[i], v[i+1]] holding q in a non-decreasing vector (v.size() >= 2).
std::size_t segment_index(const std::vector<double>& v, double q) {
  const auto it = std::upper_bound(v.begin(), v.end(), q);
  std::size_t i = static_cast<std::size_t>(it - v.begin());
  i = i == 0 ? 0 : i - 1;
  return std::min(i, v.size() - 2);
}

double lerp_at(const std::vector<double>& x, const std::vector<double>& y, double q) {
  if (x.size() == 1) return y[0];
  if (q <= x.front()) return y.front();
  if (q >= x.back()) return y.back();
  const std::size_t i = segment_index(x, q);
  const double dx = x[i + 1] - x[i];
  if (dx <= 0) return y[i + 1];
  const double t = (q - x[i]) / dx;
  return y[i] + t * (y[i + 1] - y[i]);
}

void check_layer_count(double count, double length_mm, const SegmentParams& p, const char* what) {
  if (count > kMaxLayers)
    fail(
        fmt::format("segment.h_mm = {} gives {:.0f} layers over the part's {:.1f} mm {} (at most {}); "
                    "raise segment.h_mm",
                    p.h_mm, count, length_mm, what, kMaxLayers));
}

}  // namespace

double Profile::arc_at(double zq) const {
  if (z.empty()) return 0.0;
  if (zq >= z.back()) return s.back();
  return lerp_at(z, s, zq);
}

double Profile::z_at_arc(double sq) const {
  if (z.empty()) return 0.0;
  return lerp_at(s, z, sq);
}

double Profile::radius_at(double zq) const {
  if (z.empty() || zq < z.front() || zq > z.back()) return 0.0;
  return lerp_at(z, r, zq);
}

double Profile::area_between(double z0, double z1) const {
  if (z.size() < 2 || z1 <= z0) return 0.0;
  // Cumulative area along the arc: on a segment r is linear in s.
  auto area_to = [&](double sq) {
    double a = 0;
    for (std::size_t i = 0; i + 1 < s.size(); ++i) {
      const double ds = s[i + 1] - s[i];
      if (sq <= s[i]) break;
      if (sq >= s[i + 1]) {
        a += kPi * (r[i] + r[i + 1]) * ds;
      } else {
        const double t = ds > 0 ? (sq - s[i]) / ds : 1.0;
        const double rt = r[i] + t * (r[i + 1] - r[i]);
        a += kPi * (r[i] + rt) * (sq - s[i]);
        break;
      }
    }
    return a;
  };
  return area_to(arc_at(z1)) - area_to(arc_at(z0));
}

double profile_bin_mm(const SegmentParams& params, std::size_t n, double height_mm) {
  const double p = params.h_mm * (1.0 - params.overlap);
  double b = std::max(p / 20.0, 0.5);
  if (n > 0 && height_mm > 0) b = std::max(b, 50.0 * height_mm / static_cast<double>(n));
  return std::min(b, p / 4.0);
}

Profile measure_profile(const PointCloud& cloud, double bin_mm) {
  if (cloud.empty()) fail("segment: the cloud has no points");
  if (!(bin_mm > 0) || !std::isfinite(bin_mm))
    fail(fmt::format("segment: profile bin {} mm is not positive", bin_mm));
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (const auto& p : cloud.positions) {
    zmin = std::min(zmin, double(p.z()));
    zmax = std::max(zmax, double(p.z()));
  }
  const double height = zmax - zmin;
  double bin = bin_mm;
  if (height / bin > double(kMaxBins)) bin = height / double(kMaxBins);
  const std::size_t nbins = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(height / bin)));

  // Counting sort of the radii by bin (serial: the order of values inside a bin does not matter,
  // the median and the sum of z are then taken in a fixed order).
  auto bin_of = [&](double zv) {
    const double f = (zv - zmin) / bin;
    return std::min(nbins - 1, static_cast<std::size_t>(std::max(0.0, f)));
  };
  std::vector<std::size_t> start(nbins + 1, 0);
  for (const auto& p : cloud.positions) ++start[bin_of(p.z()) + 1];
  for (std::size_t b = 0; b < nbins; ++b) start[b + 1] += start[b];
  std::vector<double> radius(cloud.size());
  std::vector<double> zsum(nbins, 0.0);
  {
    std::vector<std::size_t> fill(start.begin(), start.end() - 1);
    for (const auto& p : cloud.positions) {
      const std::size_t b = bin_of(p.z());
      radius[fill[b]++] = std::hypot(double(p.x()), double(p.y()));
      zsum[b] += p.z();
    }
  }

  Profile prof;
  prof.bin_mm = bin;
  std::vector<double> vz, vr;
  for (std::size_t b = 0; b < nbins; ++b) {
    const std::size_t n = start[b + 1] - start[b];
    if (n < 3) continue;  // too few points for a robust radius: the polyline bridges the bin
    auto first = radius.begin() + static_cast<std::ptrdiff_t>(start[b]);
    auto last = radius.begin() + static_cast<std::ptrdiff_t>(start[b + 1]);
    auto mid = first + static_cast<std::ptrdiff_t>(n / 2);
    std::nth_element(first, mid, last);
    double med = *mid;
    if (n % 2 == 0) med = 0.5 * (med + *std::max_element(first, mid));
    vz.push_back(zsum[b] / double(n));
    vr.push_back(med);
  }
  if (vz.empty()) {  // fewer than 3 points in every bin: one vertex from all points
    std::vector<double> all(radius);
    std::sort(all.begin(), all.end());
    double zs = 0;
    for (const auto& p : cloud.positions) zs += p.z();
    vz.push_back(zs / double(cloud.size()));
    vr.push_back(all[all.size() / 2]);
  }
  // Running median of 5: removes isolated bad bins, leaves monotone runs unchanged.
  if (vr.size() >= 5) {
    std::vector<double> sm(vr);
    for (std::size_t i = 2; i + 2 < vr.size(); ++i) {
      double w[5] = {vr[i - 2], vr[i - 1], vr[i], vr[i + 1], vr[i + 2]};
      std::nth_element(w, w + 2, w + 5);
      sm[i] = w[2];
    }
    vr = std::move(sm);
  }
  // Base: extrapolate the first two vertices down to the lowest point.
  if (vz.front() > zmin) {
    double rb = vr.front();
    if (vz.size() >= 2 && vz[1] - vz[0] > 1e-9) {
      rb = vr[0] + (vr[0] - vr[1]) / (vz[1] - vz[0]) * (vz[0] - zmin);
      rb = std::clamp(rb, 0.0, 2.0 * vr[0]);
    }
    prof.z.push_back(zmin);
    prof.r.push_back(rb);
  }
  prof.z.insert(prof.z.end(), vz.begin(), vz.end());
  prof.r.insert(prof.r.end(), vr.begin(), vr.end());
  // Apex: the highest point, on the axis.
  prof.z.push_back(std::max(zmax, prof.z.back()));
  prof.r.push_back(0.0);
  prof.s.assign(prof.z.size(), 0.0);
  for (std::size_t i = 1; i < prof.z.size(); ++i)
    prof.s[i] = prof.s[i - 1] + std::hypot(prof.z[i] - prof.z[i - 1], prof.r[i] - prof.r[i - 1]);
  prof.base_arc = prof.z.size() > 2 && vz.front() > zmin ? prof.s[1] : 0.0;
  return prof;
}

std::vector<Layer> paper_layers(const Profile& prof, const SegmentParams& params) {
  const double p = params.h_mm * (1.0 - params.overlap);
  const double dh = p * std::cos(params.theta_rad);  // Δh = h cos θ (paper 2.2.1)
  const double height = prof.z_max() - prof.z_min();
  const double g = std::max(1.0, std::ceil(height / dh - 1e-9));  // G = ⌈H / Δh⌉
  check_layer_count(g, height, params, "height");
  const int count = static_cast<int>(g);
  std::vector<Layer> layers(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    Layer& L = layers[static_cast<std::size_t>(k)];
    L.index = k;
    L.z_min = prof.z_min() + k * dh;                                        // Z_k
    L.z_max = k + 1 == count ? prof.z_max() : prof.z_min() + (k + 1) * dh;  // Z_{k+1}
    L.slant_mm = prof.arc_at(L.z_max) - prof.arc_at(L.z_min);
  }
  return layers;
}

std::vector<Layer> adaptive_layers(const Profile& prof, const SegmentParams& params) {
  const double p = params.h_mm * (1.0 - params.overlap);
  const double S = prof.length();
  const double g = std::max(1.0, std::ceil(S / p - 1e-9));
  check_layer_count(g, S, params, "meridian");
  const int count = static_cast<int>(g);
  const double pitch = S / count;
  std::vector<Layer> layers(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    Layer& L = layers[static_cast<std::size_t>(k)];
    L.index = k;
    L.z_min = k == 0 ? prof.z_min() : prof.z_at_arc(k * pitch);
    L.z_max = k + 1 == count ? prof.z_max() : prof.z_at_arc((k + 1) * pitch);
    L.slant_mm = prof.arc_at(L.z_max) - prof.arc_at(L.z_min);
  }
  return layers;
}

namespace {

/// The profile point (r, z) at arc length sq.
Eigen::Vector2d profile_at(const Profile& prof, double sq) {
  sq = std::clamp(sq, 0.0, prof.length());
  return {lerp_at(prof.s, prof.r, sq), lerp_at(prof.s, prof.z, sq)};
}

/// Unit tangent (dr, dz) of the profile at arc length sq: the chord over +-w.
Eigen::Vector2d profile_tangent(const Profile& prof, double sq, double w) {
  const double S = prof.length();
  double a = std::max(0.0, sq - w), b = std::min(S, sq + w);
  if (b - a < 1e-9) a = std::max(0.0, b - 2 * w), b = std::min(S, a + 2 * w);
  const Eigen::Vector2d d = profile_at(prof, b) - profile_at(prof, a);
  return d.norm() > 0 ? Eigen::Vector2d(d.normalized()) : Eigen::Vector2d(0, 1);
}

}  // namespace

Reach focus_reach(const Profile& prof, double s, int dir, const SegmentParams& params) {
  const double S = prof.length();
  const double w = std::max(5.0, 2 * prof.bin_mm);
  const double depth = std::max(0.0, params.focal_depth_mm - kFocusAllowanceMm);
  const double cos_max = std::cos(std::max(0.0, params.max_incidence_rad - kIncidenceAllowanceDeg * kPi / 180));
  const double half = 0.5 * params.h_mm;
  const Eigen::Vector2d pc = profile_at(prof, s);
  const Eigen::Vector2d tc = profile_tangent(prof, s, w);
  const Eigen::Vector2d nc(tc.y(), -tc.x());
  constexpr double kStep = 0.5;
  const double kTiltAllowance = std::tan(kTiltAllowanceDeg * kPi / 180);
  Reach r;
  for (double x = kStep;; x += kStep) {
    const double sq = s + dir * x;
    // The base: reaching the first measured vertex is reaching it (below is extrapolated).
    if (sq <= std::min(prof.base_arc, s) || sq >= S) return {dir > 0 ? S - s : s, true};
    const Eigen::Vector2d v = profile_at(prof, sq) - pc;
    const double along = std::fabs(v.dot(tc));
    if (along > half || std::fabs(v.dot(nc)) > depth - along * kTiltAllowance || profile_tangent(prof, sq, w).dot(tc) < cos_max)
      return {x - kStep, false};
    r.mm = x;
  }
}

std::vector<Layer> focus_layers(const Profile& prof, const SegmentParams& params) {
  const double S = prof.length();
  check_layer_count(std::ceil(S / std::max(params.h_mm, 1e-9)), S, params, "meridian");
  const double seam = std::max(0.0, params.seam_mm);
  constexpr double kStep = 0.5;
  std::vector<double> c, lo, hi;  // ring arc lengths and their reaches
  std::vector<double> band;       // in-focus band of each ring's line (a reach to a profile end: h/2)
  double reached = 0;             // covered from the base up to here
  while (true) {
    const bool base = c.empty();  // the first ring: its line must reach the base
    // The highest ring (scanning up from the covered edge) whose line still reaches back far enough.
    double best = -1;
    bool at_tip = false;
    Reach best_down{}, best_up{};
    for (double x = base ? 0.0 : std::max(0.0, reached - seam); x <= std::min(S, reached + params.h_mm); x += kStep) {
      if (!base && lerp_at(prof.s, prof.r, x) < kMinRingRadiusMm) {  // no ring around the tip itself
        at_tip = true;
        break;
      }
      const Reach down = focus_reach(prof, x, -1, params);
      const bool ok = base ? down.ends : x - down.mm <= reached - seam;
      if (!ok) {
        if (best >= 0) break;
        continue;
      }
      best = x, best_down = down, best_up = focus_reach(prof, x, +1, params);
      if (best_up.ends) break;  // this ring reaches the apex
    }
    if (best < 0 && at_tip) break;  // the rest of the tip is left to the coverage check (and its gate)
    if (best < 0) {  // a crease: no ring reaches back; 1 mm on, the gap left to the coverage check
      best = std::min(S, reached + 1.0);
      best_down = focus_reach(prof, best, -1, params), best_up = focus_reach(prof, best, +1, params);
    }
    c.push_back(best), lo.push_back(best - best_down.mm), hi.push_back(best + best_up.mm);
    band.push_back((best_down.ends ? 0.5 * params.h_mm : best_down.mm) + (best_up.ends ? 0.5 * params.h_mm : best_up.mm));
    check_layer_count(double(c.size()), S, params, "meridian");
    if (best_up.ends || best + best_up.mm >= S) break;
    reached = std::max(best + best_up.mm, reached + 1.0);
  }
  const std::size_t n = c.size();
  std::vector<Layer> layers(n);
  for (std::size_t k = 0; k < n; ++k) {
    Layer& L = layers[k];
    L.index = static_cast<int>(k);
    const double b0 = k == 0 ? 0.0 : 0.5 * (hi[k - 1] + lo[k]);
    const double b1 = k + 1 == n ? S : 0.5 * (hi[k] + lo[k + 1]);
    L.z_min = k == 0 ? prof.z_min() : prof.z_at_arc(b0);
    L.z_max = k + 1 == n ? prof.z_max() : prof.z_at_arc(b1);
    L.slant_mm = prof.arc_at(L.z_max) - prof.arc_at(L.z_min);
    L.ring_z = prof.z_at_arc(c[k]);
    L.ring_r = lerp_at(prof.s, prof.r, c[k]);
    L.band_mm = std::min(band[k], params.h_mm);
  }
  return layers;
}

int layer_of(const std::vector<Layer>& layers, double z) {
  // Last layer whose z_min <= z.
  int lo = 0, hi = static_cast<int>(layers.size()) - 1;
  while (lo < hi) {
    const int mid = (lo + hi + 1) / 2;
    if (layers[static_cast<std::size_t>(mid)].z_min <= z)
      lo = mid;
    else
      hi = mid - 1;
  }
  return lo;
}

}  // namespace cleanpath
