#include "cleanpath/verify/coverage.hpp"

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <tuple>

#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace {

/// One footprint. Continuous mode: the area the galvo line sweeps over one move, between the plane
/// through the start target's focal point normal to its travel axis (a0, n0) and the same plane of
/// the end target (a1, n1): where the line is at those targets. Consecutive moves share their plane,
/// so a curved ring has neither wedge gaps inside its turns nor double counts outside them (the
/// robot's orientation is continuous through a target; so is the line). Across: |y| <= hy, depth |z|
/// in the frame (o, x, y, z) of the move's midpoint. Step mode: the field x in [-hx, hx] at o.
struct Footprint {
  Eigen::Vector3d o = Eigen::Vector3d::Zero(), x = o, y = o, z = o;
  Eigen::Vector3d a0 = o, n0 = o, a1 = o, n1 = o;  // continuous: start and end planes
  double hx = 0, hy = 0, reach = 0;  // reach: radius about o holding the whole footprint
  bool sweep = false;
  int pass = 0;
};

/// The travel axis of target t's frame, signed along the move direction d.
Eigen::Vector3d travel_axis(const Eigen::Matrix3d& r, const Eigen::Vector3d& d) {
  Eigen::Vector3d x = r.col(0);
  return x.dot(d) < 0 ? Eigen::Vector3d(-x) : x;
}

}  // namespace

std::vector<std::uint16_t> footprint_counts(const PointCloud& samples, const NeighbourIndex& index, const Path& path,
                                            const CoverageParams& prm, std::vector<float>* depth) {
  const std::size_t n = samples.size();
  std::vector<std::uint16_t> count(n, 0);
  if (depth) depth->assign(n, std::numeric_limits<float>::quiet_NaN());
  if (n == 0) return count;
  if (samples.normals.size() != n) fail("footprint_counts: the samples need normals");
  const auto& ts = path.targets;

  // Footprints, grouped into passes.
  std::vector<Footprint> fps;
  int pass = -1;
  bool in_pass = false;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const Target& t = ts[i];
    const Eigen::Matrix3d r = t.orientation.toRotationMatrix();
    if (prm.mode == CleaningMode::step || t.dwell_s > 0) {
      if (t.dwell_s > 0) {
        ++pass;
        Footprint fp;
        fp.o = t.focus, fp.x = r.col(0), fp.y = r.col(1), fp.z = r.col(2);
        fp.hx = prm.field_w_mm / 2, fp.hy = prm.line_mm / 2, fp.pass = pass;
        fp.reach = std::sqrt(fp.hx * fp.hx + fp.hy * fp.hy + prm.focal_depth_mm * prm.focal_depth_mm);
        fps.push_back(fp);
      }
      in_pass = false;
      continue;
    }
    if (!t.laser || i == 0) {
      in_pass = false;
      continue;
    }
    if (!in_pass) ++pass, in_pass = true;
    // The move from target i-1 to i, in the frame of its midpoint.
    const Target& a = ts[i - 1];
    const Eigen::Vector3d mid = 0.5 * (a.focus + t.focus);
    const Eigen::Quaterniond qm = a.orientation.slerp(0.5, t.orientation);
    const Eigen::Matrix3d rm = qm.toRotationMatrix();
    const Eigen::Vector3d d = t.focus - a.focus;
    const double len = d.norm();
    if (len <= 0) continue;
    // Along-track axis: the move direction in the focal plane; across: z x along.
    Eigen::Vector3d x = d - d.dot(rm.col(2)) * rm.col(2);
    if (x.norm() < 1e-9) continue;
    x.normalize();
    const Eigen::Vector3d y = rm.col(2).cross(x);
    Footprint fp;
    fp.o = mid, fp.x = x, fp.y = y, fp.z = rm.col(2);
    fp.sweep = true;
    fp.a0 = a.focus, fp.n0 = travel_axis(a.orientation.toRotationMatrix(), d);
    fp.a1 = t.focus, fp.n1 = travel_axis(r, d);
    fp.hx = 0.5 * len, fp.hy = prm.line_mm / 2, fp.pass = pass;
    // The end planes lean from the chord's normal plane by up to dev: the footprint reaches that much
    // further along the chord at the line's ends.
    const double dev = std::acos(std::clamp(std::min(fp.n0.dot(d) / len, fp.n1.dot(d) / len), -1.0, 1.0));
    const double along = fp.hx + (fp.hy + prm.focal_depth_mm) * std::tan(std::min(dev, 1.2));
    fp.reach = std::sqrt(along * along + fp.hy * fp.hy + prm.focal_depth_mm * prm.focal_depth_mm);
    fps.push_back(fp);
  }
  const int passes = pass + 1;

  // Per pass: the samples it covers (sorted, unique) with the depth from the nearest focal plane.
  std::vector<std::vector<std::pair<std::uint32_t, float>>> hits(static_cast<std::size_t>(passes));
  std::vector<std::size_t> first(static_cast<std::size_t>(passes) + 1, fps.size());
  for (std::size_t f = fps.size(); f-- > 0;) first[static_cast<std::size_t>(fps[f].pass)] = f;
  const double cos_max = std::cos(prm.max_incidence_rad);
  tbb::parallel_for(tbb::blocked_range<int>(0, passes, 1), [&](const auto& rr) {
    for (int pi = rr.begin(); pi < rr.end(); ++pi) {
      auto& hv = hits[static_cast<std::size_t>(pi)];
      std::vector<Neighbour> found;
      for (std::size_t f = first[static_cast<std::size_t>(pi)]; f < fps.size() && fps[f].pass == pi; ++f) {
        const Footprint& fp = fps[f];
        index.radius_unordered(fp.o, fp.reach, found);
        for (const Neighbour& nb : found) {
          const Eigen::Vector3d p = samples.positions[nb.index].cast<double>();
          const Eigen::Vector3d v = p - fp.o;
          const double ay = v.dot(fp.y), az = v.dot(fp.z);
          if (std::fabs(ay) > fp.hy || std::fabs(az) > prm.focal_depth_mm) continue;
          if (fp.sweep ? ((p - fp.a0).dot(fp.n0) < 0 || (p - fp.a1).dot(fp.n1) >= 0) : std::fabs(v.dot(fp.x)) > fp.hx) continue;
          // Incidence against the beam's central axis (the galvo's own scan angle is part of the
          // process tuned on a flat test piece; what the part's curvature adds is what counts).
          if (-fp.z.dot(samples.normals[nb.index].cast<double>()) < cos_max) continue;
          hv.emplace_back(nb.index, static_cast<float>(az));
        }
      }
      // One entry per sample: the smallest |depth| (ties: the smaller depth value), deterministic.
      std::sort(hv.begin(), hv.end(), [](const auto& a, const auto& b) {
        if (a.first != b.first) return a.first < b.first;
        if (std::fabs(a.second) != std::fabs(b.second)) return std::fabs(a.second) < std::fabs(b.second);
        return a.second < b.second;
      });
      hv.erase(std::unique(hv.begin(), hv.end(), [](const auto& a, const auto& b) { return a.first == b.first; }),
               hv.end());
    }
  });
  // Combine in pass order (deterministic).
  for (int pi = 0; pi < passes; ++pi)
    for (const auto& [i, z] : hits[static_cast<std::size_t>(pi)]) {
      if (count[i] < std::numeric_limits<std::uint16_t>::max()) ++count[i];
      if (depth && (std::isnan((*depth)[i]) || std::fabs(z) < std::fabs((*depth)[i]))) (*depth)[i] = z;
    }
  return count;
}

CoverageResult simulate_coverage(const PointCloud& cloud, const NeighbourIndex& index, const Path& path,
                                 const CoverageParams& prm) {
  const SurfaceModel model(cloud, index);
  return simulate_coverage(cloud, model, path, prm);
}

CoverageSamples coverage_samples(const PointCloud& cloud, const SurfaceModel& model) {
  CoverageSamples cs;
  cs.samples = model.sample(std::clamp(model.spacing_mm(), 2.0, 5.0));
  cs.cloud.positions = cs.samples.positions;
  cs.cloud.normals = cs.samples.normals;
  cs.index = std::make_shared<const NeighbourIndex>(cs.cloud);
  cs.nearest.assign(cloud.size(), 0);
  if (!cs.cloud.empty())
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size(), 4096), [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i)
        cs.nearest[i] = cs.index->knn(cloud.positions[i].cast<double>(), 1).front().index;
    });
  return cs;
}

CoverageResult simulate_coverage(const PointCloud& cloud, const SurfaceModel& model,
                                 const Path& path, const CoverageParams& prm) {
  return simulate_coverage(cloud, model, coverage_samples(cloud, model), path, prm);
}

CoverageResult simulate_coverage(const PointCloud& cloud, const SurfaceModel& model, const CoverageSamples& prepared,
                                 const Path& path, const CoverageParams& prm) {
  CoverageResult res;
  const std::size_t n = cloud.size();
  if (prepared.nearest.size() != n || !prepared.index)
    fail(fmt::format("simulate_coverage: samples prepared for {} points, the cloud has {}", prepared.nearest.size(), n));
  const auto& ts = path.targets;
  res.samples = prepared.samples;
  const SurfaceSamples& ss = res.samples;
  const PointCloud& sc = prepared.cloud;
  std::vector<float> depth;
  res.sample_count = footprint_counts(sc, *prepared.index, path, prm, &depth);
  const std::size_t m = sc.size();
  double covered = 0, over = 0, covered_all = 0;
  for (std::size_t i = 0; i < m; ++i) {
    const double a = ss.area_mm2[i];
    if (res.sample_count[i] > 0) covered_all += a;
    if (!ss.measured[i]) continue;
    if (res.sample_count[i] > 0) covered += a;
    if (res.sample_count[i] > 1) over += a;
  }
  res.model_area_m2 = ss.total_area_mm2 * 1e-6;
  res.measured_area_m2 = ss.measured_area_mm2 * 1e-6;
  res.unscanned_area_m2 = (ss.total_area_mm2 - ss.measured_area_mm2) * 1e-6;
  res.covered_area_m2 = covered_all * 1e-6;
  res.coverage_fraction = ss.measured_area_mm2 > 0 ? covered / ss.measured_area_mm2 : 0.0;
  res.overlap_fraction = ss.measured_area_mm2 > 0 ? over / ss.measured_area_mm2 : 0.0;
  res.part_coverage_fraction = ss.total_area_mm2 > 0 ? covered_all / ss.total_area_mm2 : 0.0;

  // Per cloud point, the count and depth of its nearest sample (the report's colours).
  res.count.assign(n, 0);
  res.standoff_mm.assign(n, std::numeric_limits<float>::quiet_NaN());
  if (m > 0)
    for (std::size_t i = 0; i < n; ++i) {
      res.count[i] = res.sample_count[prepared.nearest[i]];
      res.standoff_mm[i] = depth[prepared.nearest[i]];
    }

  // Largest gap: 2 x the distance from an uncovered measured sample to the nearest covered one.
  std::size_t ncov = 0, nmeas = 0;
  for (std::size_t i = 0; i < m; ++i) ncov += res.sample_count[i] > 0, nmeas += ss.measured[i] != 0;
  if (ncov > 0) {
    // The nearest covered sample: among the sample's own nearest samples (sorted by distance, so
    // the first covered one is the nearest covered sample, exactly) for the usual small gap; an
    // index of the covered samples only for the samples deep inside a large one.
    constexpr std::size_t kNear = 32;
    std::vector<double> gap(m, 0.0);
    std::vector<char> deep(m, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m, 4096), [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        if (res.sample_count[i] || !ss.measured[i]) continue;
        deep[i] = 1;
        for (const Neighbour& nb : prepared.index->knn(sc.positions[i].cast<double>(), kNear))
          if (res.sample_count[nb.index]) {
            gap[i] = std::sqrt(nb.dist2);
            deep[i] = 0;
            break;
          }
      }
    });
    if (std::find(deep.begin(), deep.end(), 1) != deep.end()) {
      PointCloud cov;
      for (std::size_t i = 0; i < m; ++i)
        if (res.sample_count[i]) cov.positions.push_back(sc.positions[i]);
      const NeighbourIndex ci(cov);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m, 4096), [&](const auto& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i)
          if (deep[i]) gap[i] = std::sqrt(ci.knn(sc.positions[i].cast<double>(), 1).front().dist2);
      });
    }
    res.max_gap_mm = 2 * *std::max_element(gap.begin(), gap.end());
  } else if (nmeas > 0) {
    const Aabb b = bounding_box(cloud);
    res.max_gap_mm = b.extent().norm();
  }

  // Target quality against the model (file comment): every clean target is judged.
  res.target_standoff_mm.assign(ts.size(), std::numeric_limits<double>::quiet_NaN());
  res.target_incidence_deg.assign(ts.size(), std::numeric_limits<double>::quiet_NaN());
  res.target_measured.assign(ts.size(), 1);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ts.size(), 256), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const Target& t = ts[i];
      if (t.kind != TargetKind::clean) continue;
      if (!t.focus.allFinite() || !t.orientation.coeffs().allFinite()) continue;  // the gate's "finite" check
      const SurfaceModel::Projection pr = model.project(t.focus);
      res.target_standoff_mm[i] = pr.signed_distance;  // + : focal point outside the surface
      res.target_incidence_deg[i] =
          std::acos(std::clamp(-t.tool_axis().normalized().dot(pr.normal), -1.0, 1.0)) * 180 / std::numbers::pi;
      res.target_measured[i] = model.measured(pr) ? 1 : 0;
    }
  });
  for (std::size_t i = 0; i < ts.size(); ++i)
    if (ts[i].kind == TargetKind::clean && (ts[i].laser || ts[i].dwell_s > 0) && !res.target_measured[i])
      ++res.unmeasured_targets;
  double s2 = 0, i2 = 0;
  std::size_t k = 0;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    if (std::isnan(res.target_standoff_mm[i])) continue;
    const double s = res.target_standoff_mm[i], a = res.target_incidence_deg[i];
    res.standoff_error_mm.max = std::max(res.standoff_error_mm.max, std::fabs(s));
    res.incidence_deg.max = std::max(res.incidence_deg.max, a);
    s2 += s * s;
    i2 += a * a;
    ++k;
  }
  if (k) res.standoff_error_mm.rms = std::sqrt(s2 / double(k)), res.incidence_deg.rms = std::sqrt(i2 / double(k));
  return res;
}

std::pair<double, double> azimuth_range(const std::vector<char>& bin) {
  int best = 0, best_end = 0;
  for (int start = 0; start < 360; ++start) {
    if (bin[static_cast<std::size_t>(start)] || !bin[static_cast<std::size_t>((start + 359) % 360)]) continue;
    int len = 0;
    while (len < 360 && !bin[static_cast<std::size_t>((start + len) % 360)]) ++len;
    if (len > best) best = len, best_end = start + len;
  }
  const double begin = best_end % 360;
  return {begin, begin + (360 - best)};
}

std::vector<UncoveredPatch> uncovered_patches(const CoverageResult& cov) {
  const SurfaceSamples& ss = cov.samples;
  std::vector<std::uint32_t> un;  // uncovered measured samples
  for (std::size_t i = 0; i < ss.positions.size(); ++i)
    if (ss.measured[i] && i < cov.sample_count.size() && cov.sample_count[i] == 0) un.push_back(static_cast<std::uint32_t>(i));
  if (un.empty()) return {};
  PointCloud pc;
  for (const std::uint32_t i : un) pc.positions.push_back(ss.positions[i]);
  const NeighbourIndex idx(pc);
  // Link distance: 1.6 x the typical sample spacing (sqrt of the mean area per sample).
  double mean_area = 0;
  for (const std::uint32_t i : un) mean_area += ss.area_mm2[i];
  mean_area /= double(un.size());
  const double link = 1.6 * std::sqrt(std::max(mean_area, 1e-6));
  std::vector<int> comp(un.size(), -1);
  std::vector<UncoveredPatch> patches;
  std::vector<std::size_t> stack;
  for (std::size_t seed = 0; seed < un.size(); ++seed) {
    if (comp[seed] >= 0) continue;
    const int id = static_cast<int>(patches.size());
    UncoveredPatch p;
    p.z_min_mm = 1e300, p.z_max_mm = -1e300;
    std::vector<char> az_bin(360, 0);
    comp[seed] = id;
    stack.assign(1, seed);
    while (!stack.empty()) {  // depth-first in index order: the same patches whatever the threads
      const std::size_t k = stack.back();
      stack.pop_back();
      const std::uint32_t i = un[k];
      const Eigen::Vector3d q = ss.positions[i].cast<double>();
      p.area_mm2 += ss.area_mm2[i];
      p.centre += ss.area_mm2[i] * q;
      p.z_min_mm = std::min(p.z_min_mm, q.z()), p.z_max_mm = std::max(p.z_max_mm, q.z());
      double a = std::atan2(q.y(), q.x()) * 180 / std::numbers::pi;
      if (a < 0) a += 360;
      az_bin[static_cast<std::size_t>(std::min(359.0, std::floor(a)))] = 1;
      for (const Neighbour& nb : idx.radius(q, link))
        if (comp[nb.index] < 0) comp[nb.index] = id, stack.push_back(nb.index);
    }
    p.centre /= p.area_mm2;
    std::tie(p.azimuth_begin_deg, p.azimuth_end_deg) = azimuth_range(az_bin);
    patches.push_back(p);
  }
  std::stable_sort(patches.begin(), patches.end(), [](const UncoveredPatch& a, const UncoveredPatch& b) {
    if (a.area_mm2 != b.area_mm2) return a.area_mm2 > b.area_mm2;
    return a.z_min_mm < b.z_min_mm;
  });
  return patches;
}

std::string describe(const UncoveredPatch& p) {
  if (p.azimuth_end_deg - p.azimuth_begin_deg >= 359)
    return fmt::format("{:.1f} cm2 all round, height {:.0f}..{:.0f} mm", p.area_mm2 / 100, p.z_min_mm, p.z_max_mm);
  const double end = std::fmod(p.azimuth_end_deg, 360.0);
  return fmt::format("{:.1f} cm2 at azimuth {:.0f}..{:.0f} deg{}, height {:.0f}..{:.0f} mm", p.area_mm2 / 100,
                     p.azimuth_begin_deg, end, p.azimuth_end_deg > 360 ? " through 0" : "", p.z_min_mm, p.z_max_mm);
}

std::vector<std::string> describe_largest(const std::vector<UncoveredPatch>& patches, std::size_t count) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < patches.size() && i < count; ++i) out.push_back(describe(patches[i]));
  if (patches.size() > count) out.push_back(fmt::format("{} more patches in plan.json (uncovered)", patches.size() - count));
  return out;
}

}  // namespace cleanpath
