#include "cleanpath/plan/touch_up.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <tuple>

#include "cleanpath/core/error.hpp"
#include "plan/pose.hpp"

namespace cleanpath {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;
constexpr double kDeg = std::numbers::pi / 180;

/// r(s) on the meridian polyline (by arc length: unambiguous at a flat top, unlike r(z)).
double radius_at_arc(const Profile& m, double s) {
  if (m.s.empty()) return 0;
  if (s <= m.s.front()) return m.r.front();
  if (s >= m.s.back()) return m.r.back();
  const std::size_t i = static_cast<std::size_t>(std::upper_bound(m.s.begin(), m.s.end(), s) - m.s.begin());
  const double ds = m.s[i] - m.s[i - 1];
  return m.r[i - 1] + (ds > 0 ? (s - m.s[i - 1]) / ds : 0.0) * (m.r[i] - m.r[i - 1]);
}

struct Arc {
  int region = 0;
  double s = 0;        // meridian arc length of the ring
  double a0 = 0, a1 = 0;  // azimuth, a1 > a0
};

struct Pose {
  Eigen::Vector3d u = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::UnitZ();
};

/// The model's surface point and normal at azimuth a on the ring at meridian arc s.
Pose surface_at(const SurfaceModel& model, const Profile& m, double s, double a) {
  const double r = radius_at_arc(m, s), z = m.z_at_arc(s);
  const SurfaceModel::Projection pr = model.project(Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z));
  return {pr.point, pr.normal};
}

Target make_target(const Eigen::Vector3d& q, const Eigen::Matrix3d& r, double focal_mm, TargetKind kind, int region) {
  Target t;
  t.position = q;
  t.orientation = Eigen::Quaterniond(r).normalized();
  if (t.orientation.w() < 0) t.orientation.coeffs() *= -1;
  t.focus = q + focal_mm * r.col(2);
  t.kind = kind;
  t.layer = -1;
  t.slice = -1;
  t.region = region;
  t.touch_up = true;
  return t;
}

/// `t` lifted along its tool axis (plan_detail::lifted) as a target of the touch-up pass.
Target lift(const Target& t, double d, TargetKind kind, double speed) {
  Target l = plan_detail::lifted(t, d, kind, speed);
  l.fine = false;
  l.layer = -1;
  l.touch_up = true;
  return l;
}

/// The azimuthal direction at azimuth a (the travel of a ring station, plan.cpp ring_travel).
Eigen::Vector3d azimuthal(double a) { return Eigen::Vector3d(-std::sin(a), std::cos(a), 0.0); }

}  // namespace

TouchUpResult add_touch_up(Plan& plan, const std::vector<TouchUpSpot>& spots, const PlanParams& pp,
                           const Profile& meridian, const SegmentParams& sp, const std::vector<AzimuthRange>& regions_in) {
  if (!pp.model) fail("the touch-up pass needs the part's surface model");
  const SurfaceModel& model = *pp.model;
  TouchUpResult res;
  if (spots.empty() || meridian.s.empty()) return res;
  const std::vector<AzimuthRange> regions = regions_in.empty() ? std::vector<AzimuthRange>{{0.0, kTwoPi}} : regions_in;
  const double S = meridian.length();
  // The highest ring the focus layering would plan: radius >= kMinRingRadiusMm.
  double s_cap = 0;
  for (std::size_t i = 0; i < meridian.s.size(); ++i)
    if (meridian.r[i] >= kMinRingRadiusMm) s_cap = meridian.s[i];
  const double margin_mm = 10;  // arc past each end of a spot

  // Arcs: per spot, rings whose in-focus reach spans the spot's meridian extent.
  std::vector<Arc> arcs;
  for (const TouchUpSpot& spot : spots) {
    const double s_lo = meridian.arc_at(spot.z_min), s_hi = std::max(meridian.arc_at(spot.z_max), s_lo);
    const double mid = std::clamp(0.5 * (s_lo + s_hi), 0.0, std::min(s_cap, S));
    const double up = focus_reach(meridian, mid, +1, sp).mm, down = focus_reach(meridian, mid, -1, sp).mm;
    int n = 1;
    if (mid - down > s_lo || mid + up < s_hi) {
      const double pitch = std::max(2 * std::min(up, down) - sp.seam_mm, 5.0);
      n = std::max(1, static_cast<int>(std::ceil((s_hi - s_lo) / pitch)));
    }
    // The spot's rings (heights clamped below the smallest ring: one arc per distinct height), and
    // the bound on their number (TouchUpResult::skipped_spots): what the spot needs is one ring per
    // line of its meridian extent.
    std::vector<double> heights;
    double length = 0;
    for (int k = 0; k < n; ++k) {
      const double s = std::clamp(n == 1 ? mid : s_lo + (k + 0.5) * (s_hi - s_lo) / n, 0.0, std::min(s_cap, S));
      if (!heights.empty() && std::abs(s - heights.back()) < 1e-6) continue;
      heights.push_back(s);
      const double r = std::max(radius_at_arc(meridian, s), kMinRingRadiusMm);
      length += std::min(kTwoPi, spot.azimuth_end - spot.azimuth_begin + 2 * margin_mm / r) * r;
    }
    const double needed = std::ceil((s_hi - s_lo) / std::max(sp.h_mm, 1.0)) + 1;
    if (static_cast<double>(heights.size()) > kTouchUpRingFactor * needed) {
      ++res.skipped_spots;
      res.skipped_area_mm2 += spot.area_mm2;
      res.skipped_length_mm += length;
      continue;
    }
    bool any = false;
    for (const double s : heights) {
      const double r = std::max(radius_at_arc(meridian, s), kMinRingRadiusMm);
      double a0 = spot.azimuth_begin - margin_mm / r, a1 = spot.azimuth_end + margin_mm / r;
      if (a1 - a0 >= kTwoPi) a1 = a0 + kTwoPi;
      for (std::size_t g = 0; g < regions.size(); ++g) {
        const AzimuthRange& R = regions[g];
        if (R.full()) {
          arcs.push_back({static_cast<int>(g), s, a0, a1});
          any = true;
          continue;
        }
        for (int wrap = -1; wrap <= 2; ++wrap) {
          const double b = R.begin + wrap * kTwoPi, e = R.end + wrap * kTwoPi;
          const double lo = std::max(a0, b), hi = std::min(a1, e);
          if (hi - lo > 1e-9) arcs.push_back({static_cast<int>(g), s, lo, hi}), any = true;
        }
      }
    }
    if (any) ++res.spots;
  }
  // Per region: by height, then azimuth (deterministic).
  std::sort(arcs.begin(), arcs.end(), [](const Arc& x, const Arc& y) {
    return std::tie(x.region, x.s, x.a0, x.a1) < std::tie(y.region, y.s, y.a0, y.a1);
  });

  const bool step = pp.process.mode == CleaningMode::step;
  const double travel = pp.travel_speed_mm_s;
  auto& ts = plan.path.targets;
  // Regions from the last to the first: an insertion leaves the earlier regions' indices alone.
  for (int g = static_cast<int>(regions.size()) - 1; g >= 0; --g) {
    std::vector<const Arc*> mine;
    for (const Arc& a : arcs)
      if (a.region == g) mine.push_back(&a);
    if (mine.empty()) continue;
    std::size_t end = ts.size();
    while (end > 0 && ts[end - 1].region != g) --end;
    if (end == 0) continue;  // the region has no path to follow (nothing planned there)
    std::size_t last = end - 1;  // the region's retract, if it has one: it moves to after the arcs
    const bool had_retract = ts[last].kind == TargetKind::retract;
    if (had_retract && last > 0 && ts[last - 1].region == g) --last;
    Target cur = ts[last];
    std::vector<Target> block;
    const double region_begin = regions[static_cast<std::size_t>(g)].begin;
    for (const Arc* arc : mine) {
      const double r = radius_at_arc(meridian, arc->s);
      const double len = r * (arc->a1 - arc->a0);              // of the focal points
      const double head_len = (r + pp.focal_mm) * (arc->a1 - arc->a0);  // of the tool points (at most)
      std::vector<double> az;
      if (step) {
        const int n = std::max(1, static_cast<int>(std::ceil(len / (0.9 * pp.process.field_w_mm))));
        for (int i = 0; i < n; ++i) az.push_back(arc->a0 + (i + 0.5) * (arc->a1 - arc->a0) / n);
      } else {
        const int n = std::max({1, static_cast<int>(std::ceil(head_len / pp.max_step_mm)),
                                static_cast<int>(std::ceil((arc->a1 - arc->a0) / (4 * kDeg)))});
        for (int i = 0; i <= n; ++i) az.push_back(arc->a0 + (arc->a1 - arc->a0) * i / n);
      }
      // x along +azimuth, its sign kept from the previous target (no 180 deg roll where none is needed).
      std::vector<Target> stations;
      Eigen::Vector3d px = cur.orientation.toRotationMatrix().col(0);
      for (std::size_t i = 0; i < az.size(); ++i) {
        const Pose p = surface_at(model, meridian, arc->s, az[i]);
        const Eigen::Matrix3d frame = plan_detail::tool_frame(p.n, azimuthal(az[i]), &px);
        px = frame.col(0);
        Target t = make_target(p.u + pp.focal_mm * p.n, frame, pp.focal_mm, TargetKind::clean, g);
        if (step) {
          t.speed_mm_s = travel;
          t.dwell_s = plan.rates.dwell_s;
          t.fine = true;
        } else {
          t.speed_mm_s = i == 0 ? travel : plan.rates.tcp_speed_mm_s;
          t.laser = i > 0;
          t.fine = i == 0 || i + 1 == az.size();
        }
        stations.push_back(t);
      }
      // Lift, transit at the approach standoff over the model, approach.
      const Target up = lift(cur, pp.approach_mm, TargetKind::retract, travel);
      block.push_back(up);
      const Target down = lift(stations.front(), pp.approach_mm, TargetKind::approach, travel);
      {
        // Wrapped about the region's middle: the region's last target (a retract) may lie a little
        // before its begin, and wrapped from the begin it went a whole turn round the part (issue 18).
        const AzimuthRange& rg = regions[static_cast<std::size_t>(g)];
        const double b = rg.full() ? region_begin : region_begin + 0.5 * (rg.end - rg.begin) - std::numbers::pi;
        double th0 = plan_detail::wrap_from(std::atan2(cur.focus.y(), cur.focus.x()), b);
        double th1 = plan_detail::wrap_from(std::atan2(stations.front().focus.y(), stations.front().focus.x()), b);
        if (regions[static_cast<std::size_t>(g)].full()) th1 = th0 + std::remainder(th1 - th0, kTwoPi);
        const double s0 = meridian.arc_at(cur.focus.z()), s1 = arc->s;
        const double dist = (down.position - up.position).norm();
        int m = std::max(1, static_cast<int>(std::ceil(std::max(std::fabs(th1 - th0) / (4 * kDeg), dist / pp.max_step_mm))));
        std::vector<Target> transit;
        // The waypoints follow the offset surface, longer than the chord: more until every step fits.
        for (int round = 0; round < 6; ++round) {
          transit.clear();
          double worst = 0;
          Eigen::Vector3d prev = up.position;
          for (int j = 1; j < m; ++j) {
            const double f = double(j) / m;
            const double th = th0 + f * (th1 - th0), s = s0 + f * (s1 - s0);
            const Pose p = surface_at(model, meridian, s, th);
            const Eigen::Quaterniond q = up.orientation.slerp(f, down.orientation).normalized();
            Target w = make_target(p.u + (pp.focal_mm + pp.approach_mm) * p.n, q.toRotationMatrix(), pp.focal_mm,
                                   TargetKind::transition, g);
            w.speed_mm_s = travel;
            worst = std::max(worst, (w.position - prev).norm());
            prev = w.position;
            transit.push_back(w);
          }
          worst = std::max(worst, (down.position - prev).norm());
          if (worst <= pp.max_step_mm) break;
          m = static_cast<int>(std::ceil(m * worst / (0.95 * pp.max_step_mm)));
        }
        block.insert(block.end(), transit.begin(), transit.end());
      }
      Target dn = down;
      dn.fine = true;
      block.push_back(dn);
      block.insert(block.end(), stations.begin(), stations.end());
      ++res.arcs;
      cur = stations.back();
    }
    Target rt = lift(cur, pp.approach_mm, TargetKind::retract, travel);
    rt.fine = true;
    block.push_back(rt);
    const std::size_t at = had_retract ? end - 1 : end;
    if (had_retract) ts.erase(ts.begin() + static_cast<std::ptrdiff_t>(at));
    ts.insert(ts.begin() + static_cast<std::ptrdiff_t>(at), block.begin(), block.end());
  }

  // Skip: no laser over surface the scan did not measure, as for the rest of the plan.
  if (pp.unscanned == UnscannedPolicy::skip)
    plan.unscanned_off_targets += plan_detail::laser_off_over_unscanned(plan.path, model, /*touch_up_only=*/true);
  for (std::size_t i = 0; i < ts.size(); ++i) {
    if (!ts[i].touch_up) continue;
    ++res.targets;
    if (ts[i].laser && i > 0) res.clean_length_mm += (ts[i].focus - ts[i - 1].focus).norm();
  }
  update_metrics(plan);
  return res;
}

}  // namespace cleanpath
