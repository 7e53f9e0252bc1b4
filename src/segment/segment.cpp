// Segmentation into the slice database (paper 2.2.1): layers, sectors, merging of small slices.
#include "cleanpath/segment/segment.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/log.hpp"
#include "cleanpath/segment/layers.hpp"
#include "cleanpath/segment/projection.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;

// A run of sectors [start, start + len) (cyclic) of one layer that forms one slice.
struct Group {
  int start = 0, len = 1;
  std::size_t count = 0;
};

struct LayerWork {
  std::vector<std::uint32_t> points;  // ascending
  std::vector<int> sector;            // per point of `points`
  RingMeasure ring;
  int n = 0;
  std::vector<Group> groups;      // ordered by start (cyclic order)
  std::vector<int> sector_group;  // per sector: index into groups, -1 = not covered
};

int cyclic_gap(int from_end, int to_start, int n) { return ((to_start - from_end) % n + n) % n; }

// Merges groups below min_points with an adjacent group (the smaller angular gap first, then
// fewer points, then the preceding one) until all are large enough or one is left.
void merge_in_layer(LayerWork& L, int layer, int min_points, std::vector<std::string>& notes) {
  const int n = L.n;
  auto name = [](const Group& g, int nn) {
    return g.len == 1 ? fmt::format("sector {}", g.start)
                      : fmt::format("sectors {}-{}", g.start, (g.start + g.len - 1) % nn);
  };
  while (L.groups.size() > 1) {
    std::size_t gi = L.groups.size();
    for (std::size_t i = 0; i < L.groups.size(); ++i)
      if (L.groups[i].count < static_cast<std::size_t>(min_points) &&
          (gi == L.groups.size() || L.groups[i].count < L.groups[gi].count))
        gi = i;
    if (gi == L.groups.size()) break;
    const std::size_t m = L.groups.size();
    const std::size_t prev = (gi + m - 1) % m, next = (gi + 1) % m;
    const Group& g = L.groups[gi];
    const int gap_next = cyclic_gap(g.start + g.len, L.groups[next].start, n);
    const int gap_prev = cyclic_gap(L.groups[prev].start + L.groups[prev].len, g.start, n);
    // The truly adjacent neighbour first (smaller gap of empty sectors), then the one with fewer
    // points, then the preceding one.
    bool use_next;
    if (gap_next != gap_prev)
      use_next = gap_next < gap_prev;
    else
      use_next = prev != next && L.groups[next].count < L.groups[prev].count;
    const std::size_t left = use_next ? gi : prev, right = use_next ? next : gi;
    const std::size_t other = use_next ? next : prev;
    Group merged;
    merged.start = L.groups[left].start;
    const int gap = cyclic_gap(L.groups[left].start + L.groups[left].len, L.groups[right].start, n);
    merged.len = L.groups[left].len + gap + L.groups[right].len;
    merged.count = L.groups[left].count + L.groups[right].count;
    notes.push_back(fmt::format("layer {}: {} ({} points) merged with {} ({} points) into one slice over {}",
                                layer, name(g, n), g.count, name(L.groups[other], n), L.groups[other].count,
                                name(merged, n)));
    L.groups[left] = merged;
    L.groups.erase(L.groups.begin() + static_cast<std::ptrdiff_t>(right));
  }
  L.sector_group.assign(static_cast<std::size_t>(n), -1);
  for (std::size_t i = 0; i < L.groups.size(); ++i)
    for (int k = 0; k < L.groups[i].len; ++k)
      L.sector_group[static_cast<std::size_t>((L.groups[i].start + k) % n)] = static_cast<int>(i);
}

}  // namespace

Layering parse_layering(const std::string& name) {
  if (name == "paper") return Layering::paper;
  if (name == "adaptive") return Layering::adaptive;
  if (name == "focus") return Layering::focus;
  fail("segment.layering must be 'focus', 'adaptive' or 'paper' (got '" + name + "')");
}
std::string layering_name(Layering l) {
  return l == Layering::paper ? "paper" : l == Layering::adaptive ? "adaptive" : "focus";
}

Labelling parse_labelling(const std::string& name) {
  if (name == "projection") return Labelling::projection;
  if (name == "polar") return Labelling::polar;
  fail("segment.labelling must be 'projection' or 'polar' (got '" + name + "')");
}
std::string labelling_name(Labelling l) { return l == Labelling::projection ? "projection" : "polar"; }

void validate(const SegmentParams& p) {
  if (!(p.h_mm > 0) || !std::isfinite(p.h_mm))
    fail(fmt::format("segment.h_mm must be a positive length in mm (got {})", p.h_mm));
  if (!(p.theta_rad >= 0 && p.theta_rad < kPi / 2))
    fail(fmt::format("segment.theta_deg must be in [0, 90) degrees (got {})", p.theta_rad * 180.0 / kPi));
  if (!(p.overlap >= 0 && p.overlap < 1))
    fail(fmt::format("segment.overlap must be in [0, 1) (got {})", p.overlap));
  if (!(p.pixel_mm > 0) || !std::isfinite(p.pixel_mm))
    fail(fmt::format("segment.pixel_mm must be a positive length in mm (got {})", p.pixel_mm));
  if (!(p.w_mm > 0) || !std::isfinite(p.w_mm))
    fail(fmt::format("segment.w_mm must be a positive length in mm (got {})", p.w_mm));
  if (p.min_points < 1) fail(fmt::format("segment.min_points must be at least 1 (got {})", p.min_points));
  if (!(p.seam_mm >= 0 && p.seam_mm < p.h_mm))
    fail(fmt::format("segment.seam_mm must be in [0, segment.h_mm) (got {})", p.seam_mm));
  if (!(p.focal_depth_mm > 0) || !std::isfinite(p.focal_depth_mm))
    fail(fmt::format("laser.focal_depth_mm must be a positive length in mm (got {})", p.focal_depth_mm));
  if (!(p.max_incidence_rad > 0 && p.max_incidence_rad < kPi / 2))
    fail(fmt::format("laser.max_incidence_deg must be in (0, 90) degrees (got {})", p.max_incidence_rad * 180.0 / kPi));
}

namespace {
/// Rejects a cloud that no radome scan can be (the same thresholds as align's check): points that
/// coincide or lie on a line or a plane (principal spreads s1 >= s2 >= s3 with s2 or s3 below
/// 1e-3 s1). Layers of such a cloud would be empty or zero-height and its "sectors" meaningless. (A
/// small cloud that does span a volume is fine: it becomes one slice by merging.)
void check_spans_volume(const PointCloud& cloud) {
  const std::size_t n = cloud.size();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.positions) mean += p.cast<double>();
  mean /= double(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : cloud.positions) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
  }
  cov /= double(n);
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov, Eigen::EigenvaluesOnly)
                                 .eigenvalues()
                                 .cwiseMax(0.0);  // ascending
  const double s1 = std::sqrt(ev[2]), s2 = std::sqrt(ev[1]), s3 = std::sqrt(ev[0]);
  if (s1 < 1e-3) fail(fmt::format("segment: all {} points coincide (spread {:.3g} mm); nothing to cut", n, s1));
  if (s2 < 1e-3 * s1)
    fail(fmt::format("segment: the points lie on a line (spread {:.4g} mm along it, {:.3g} mm across); a radome "
                     "scan spans a volume",
                     s1, s2));
  if (s3 < 1e-3 * s1)
    fail(fmt::format("segment: the points lie on a plane (thickness {:.3g} mm over a spread of {:.4g} mm); a "
                     "radome scan spans a volume",
                     s3, s1));
}
}  // namespace

Slices segment(const PointCloud& cloud, const SegmentParams& params) {
  validate(params);
  if (cloud.empty()) fail("segment: the cloud has no points");
  if (cloud.size() > std::numeric_limits<std::uint32_t>::max())
    fail(fmt::format("segment: {} points is more than the {} a slice index can hold", cloud.size(),
                     std::numeric_limits<std::uint32_t>::max()));
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.positions[i];
    if (!p.allFinite()) fail(fmt::format("segment: point {} has a non-finite coordinate", i));
    zmin = std::min(zmin, double(p.z()));
    zmax = std::max(zmax, double(p.z()));
  }
  check_spans_volume(cloud);

  // Layers (paper 2.2.1, Z direction).
  const Profile prof = measure_profile(cloud, profile_bin_mm(params, cloud.size(), zmax - zmin));
  Slices out;
  out.layers =
      params.layering == Layering::paper      ? paper_layers(prof, params)
      : params.layering == Layering::adaptive ? adaptive_layers(prof, params)
                                              : focus_layers(params.meridian ? *params.meridian : prof, params);
  const std::size_t G = out.layers.size();

  std::vector<LayerWork> work(G);
  std::vector<int> point_layer(cloud.size());
  {
    std::vector<std::size_t> count(G, 0);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      point_layer[i] = layer_of(out.layers, cloud.positions[i].z());
      ++count[static_cast<std::size_t>(point_layer[i])];
    }
    for (std::size_t k = 0; k < G; ++k) work[k].points.reserve(count[k]);
    for (std::size_t i = 0; i < cloud.size(); ++i)
      work[static_cast<std::size_t>(point_layer[i])].points.push_back(static_cast<std::uint32_t>(i));
  }

  // Sectors (paper 2.2.1, projection-based), one layer per task: each task writes only its own
  // LayerWork, so the result does not depend on the thread count.
  const double w_eff = params.w_mm * (1.0 - params.overlap);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, G, 1), [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t k = range.begin(); k != range.end(); ++k) {
          LayerWork& L = work[k];
          if (L.points.empty()) continue;
          const Layer& layer = out.layers[k];
          // Closing size from the point spacing on the surface (area of the band / points): the
          // largest empty disc among N random points is about 1.7 spacings across.
          const double area = prof.area_between(layer.z_min, layer.z_max);
          const double spacing = area > 0 ? std::sqrt(area / double(L.points.size())) : params.pixel_mm;
          const double closing = std::max(params.pixel_mm, 1.7 * spacing);
          RingLabels rl = project_ring(cloud, L.points, params.pixel_mm, closing, w_eff,
                                       params.labelling == Labelling::projection);
          L.ring = rl.ring;
          L.n = rl.sectors;
          L.sector = params.labelling == Labelling::projection ? std::move(rl.sector)
                                                               : label_polar(cloud, L.points, L.n);
        }
      });

  // Per layer: groups of sectors, merged when too small.
  std::size_t raised = 0;
  double raised_max = 0, raised_first_mm = 0;
  for (std::size_t k = 0; k < G; ++k) {
    LayerWork& L = work[k];
    Layer& layer = out.layers[k];
    layer.circumference_mm = L.ring.circumference_mm;
    layer.sectors = L.n;
    if (L.points.empty()) {
      out.merged_notes.push_back(
          fmt::format("layer {}: no points (z {:.1f} to {:.1f} mm)", k, layer.z_min, layer.z_max));
      continue;
    }
    if (L.ring.pixel_mm > params.pixel_mm) {
      if (raised++ == 0) raised_first_mm = 2 * L.ring.outer_radius_mm;
      raised_max = std::max(raised_max, L.ring.pixel_mm);
    }
    if (!L.ring.closed)
      log::debug("segment: layer {}: the scan does not go all round the axis; W = 2 pi r_out = {:.1f} mm", k,
                 L.ring.circumference_mm);
    std::vector<std::size_t> counts(static_cast<std::size_t>(L.n), 0);
    for (const int s : L.sector) ++counts[static_cast<std::size_t>(s)];
    std::vector<int> empty;
    for (int s = 0; s < L.n; ++s) {
      if (counts[static_cast<std::size_t>(s)] == 0) {
        empty.push_back(s);
      } else {
        L.groups.push_back({s, 1, counts[static_cast<std::size_t>(s)]});
      }
    }
    if (!empty.empty()) {
      std::vector<std::string> runs;  // "5-21", "3"
      for (std::size_t i = 0; i < empty.size();) {
        std::size_t j = i;
        while (j + 1 < empty.size() && empty[j + 1] == empty[j] + 1) ++j;
        runs.push_back(j == i ? fmt::format("{}", empty[i]) : fmt::format("{}-{}", empty[i], empty[j]));
        i = j + 1;
      }
      out.merged_notes.push_back(fmt::format("layer {}: sector{} {} of {} ha{} no points (a gap in the scan)",
                                             k, empty.size() > 1 ? "s" : "", fmt::join(runs, ", "), L.n,
                                             empty.size() > 1 ? "ve" : "s"));
    }
    merge_in_layer(L, static_cast<int>(k), params.min_points, out.merged_notes);
  }
  if (raised > 0)  // one warning for all layers (a large part would print one per layer)
    log::warn("segment: {} layer(s) too large for the projection image (the first {:.0f} mm across): pixel raised "
              "from {} mm up to {:.3f} mm (images are at most {} pixels a side and {} pixels per point above {:.0f} M)",
              raised, raised_first_mm, params.pixel_mm, raised_max, kMaxImageSide, kMaxPixelsPerPoint,
              kFreeImagePixels / 1e6);

  // A layer left with one slice below min_points (a small cap, a band mostly missing from the
  // scan) goes into the nearest layer with slices, below first, into the slice at its azimuth.
  // redirect[k] = (layer, group) that layer k's single group went into.
  std::vector<std::pair<int, int>> redirect(G, {-1, -1});
  auto alive = [&](std::size_t k) { return !work[k].groups.empty() && redirect[k].first < 0; };
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t k = 0; k < G; ++k) {
      if (!alive(k) || work[k].groups.size() != 1 ||
          work[k].groups[0].count >= static_cast<std::size_t>(params.min_points))
        continue;
      int target = -1;
      for (int d = 1; d < static_cast<int>(G) && target < 0; ++d) {
        const int below = static_cast<int>(k) - d, above = static_cast<int>(k) + d;
        if (below >= 0 && alive(static_cast<std::size_t>(below)))
          target = below;
        else if (above < static_cast<int>(G) && alive(static_cast<std::size_t>(above)))
          target = above;
      }
      if (target < 0) break;  // the whole cloud is one small slice
      // The small group's mean azimuth picks the target slice.
      double sx = 0, sy = 0;
      for (const std::uint32_t i : work[k].points) {
        sx += cloud.positions[i].x();
        sy += cloud.positions[i].y();
      }
      LayerWork& T = work[static_cast<std::size_t>(target)];
      const int ts = sector_of_angle(std::atan2(sy, sx), T.n);
      int tg = T.sector_group[static_cast<std::size_t>(ts)];
      for (int d = 1; tg < 0 && d <= T.n; ++d)  // the azimuth falls in a gap: nearest covered sector
        for (const int s : {ts - d, ts + d})
          if (tg < 0) tg = T.sector_group[static_cast<std::size_t>(((s % T.n) + T.n) % T.n)];
      T.groups[static_cast<std::size_t>(tg)].count += work[k].groups[0].count;
      redirect[k] = {target, tg};
      out.merged_notes.push_back(
          fmt::format("layer {}: its only slice ({} points) merged into layer {} sector {}", k,
                      work[k].groups[0].count, target, T.groups[static_cast<std::size_t>(tg)].start));
      changed = true;
    }
  }

  // Slice ids in (layer, start sector) order.
  std::vector<std::vector<int>> group_id(G);
  for (std::size_t k = 0; k < G; ++k) {
    group_id[k].assign(work[k].groups.size(), -1);
    if (redirect[k].first >= 0) continue;
    const double alpha = work[k].n > 0 ? kTwoPi / work[k].n : kTwoPi;
    const double layer_area = prof.area_between(out.layers[k].z_min, out.layers[k].z_max);
    for (std::size_t gi = 0; gi < work[k].groups.size(); ++gi) {
      const Group& g = work[k].groups[gi];
      Slice s;
      s.id = static_cast<int>(out.slices.size());
      s.layer = static_cast<int>(k);
      s.sector = g.start;
      s.angle_min = g.start * alpha;
      s.angle_max = (g.start + g.len) * alpha;
      s.area_mm2 = layer_area * g.len / std::max(1, work[k].n);
      group_id[k][gi] = s.id;
      out.slices.push_back(std::move(s));
    }
  }
  // Layers merged into others: follow the redirect chain (a target may itself have moved).
  auto resolve = [&](std::size_t k, int gi) {
    std::pair<int, int> at{static_cast<int>(k), gi};
    while (redirect[static_cast<std::size_t>(at.first)].first >= 0)
      at = redirect[static_cast<std::size_t>(at.first)];
    return group_id[static_cast<std::size_t>(at.first)][static_cast<std::size_t>(at.second)];
  };
  for (std::size_t k = 0; k < G; ++k)
    if (redirect[k].first >= 0) {
      const int id = resolve(k, 0);
      out.slices[static_cast<std::size_t>(id)].area_mm2 +=
          prof.area_between(out.layers[k].z_min, out.layers[k].z_max);
    }

  // Points -> slices, in index order (so each slice's list is ascending), then centroids.
  out.point_slice.assign(cloud.size(), -1);
  std::vector<std::size_t> pos(G, 0);
  std::vector<std::size_t> sizes(out.slices.size(), 0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto k = static_cast<std::size_t>(point_layer[i]);
    const int sec = work[k].sector[pos[k]++];
    const int gi = work[k].sector_group[static_cast<std::size_t>(sec)];
    const int id = resolve(k, gi);
    out.point_slice[i] = id;
    ++sizes[static_cast<std::size_t>(id)];
  }
  for (std::size_t s = 0; s < out.slices.size(); ++s) out.slices[s].points.reserve(sizes[s]);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    Slice& s = out.slices[static_cast<std::size_t>(out.point_slice[i])];
    s.points.push_back(static_cast<std::uint32_t>(i));
    s.centroid += cloud.positions[i].cast<double>();
  }
  for (Slice& s : out.slices)
    if (!s.points.empty()) s.centroid /= double(s.points.size());
  return out;
}

}  // namespace cleanpath
