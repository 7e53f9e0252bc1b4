#include "cleanpath/plan/plan.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "cleanpath/core/error.hpp"
#include "cleanpath/plan/bspline.hpp"
#include "plan/pose.hpp"
#include "plan/require.hpp"

namespace cleanpath {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;
/// Largest turn of the surface normal between consecutive stations (plan.hpp, "Stations").
constexpr double kMaxStationTurn = 4.0 * std::numbers::pi / 180;

using plan_detail::lifted;
using plan_detail::require;
using plan_detail::tool_frame;
using plan_detail::wrap_from;

/// The direction of travel that orients the galvo line at a ring's station: the azimuthal direction
/// at the surface point u (signed along the curve's derivative), so that the line lies along the
/// meridian, across the band, as the layering assumed (segment/layers.hpp). The curve's own tangent
/// carries the tool points' noise (a normal 0.1 deg off moves a tool point 0.5 mm at L = 300) and
/// bent 6-10 deg at the ends of open arcs, leaving a wedge at every region border. Near the axis
/// (the azimuth undefined) the curve's tangent.
Eigen::Vector3d ring_travel(const Eigen::Vector3d& u, const Eigen::Vector3d& derivative) {
  Eigen::Vector3d az(-u.y(), u.x(), 0.0);
  if (az.norm() < 1.0) return derivative;
  return az.dot(derivative) < 0 ? Eigen::Vector3d(-az) : az;
}

/// Rotation about the part axis (z).
Eigen::Matrix3d rot_z(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

/// A pose the path passes through at a cleaning point (or a region border).
struct Station {
  Eigen::Vector3d surface;  ///< u
  Eigen::Vector3d normal;   ///< n
  int slice = -1;
};

/// Stations between consecutive ones (plan.hpp, "Stations"), on the measured surface.
/// The surface at q: the part's surface model when there is one (plan/surface_model.hpp: smooth, the
/// surface the verifier judges against), else the measured surface (the probe; nothing in a scan gap).
std::optional<Station> surface_station(const Eigen::Vector3d& q, const SurfaceProbe& probe, const SurfaceModel* model) {
  if (model) {
    const SurfaceModel::Projection mp = model->project(q);
    return Station{mp.point, mp.normal, -1};
  }
  const SurfaceProbe::Result pr = probe.probe(q);
  if (!pr.in_gap) return Station{pr.point, pr.normal, -1};
  return std::nullopt;
}

std::vector<Station> densify(const std::vector<Station>& st, bool closed, double spacing, const SurfaceProbe& probe,
                             const SurfaceModel* model) {
  std::vector<Station> out;
  const std::size_t m = st.size();
  const std::size_t pairs = closed ? m : m - 1;
  for (std::size_t k = 0; k < m; ++k) {
    out.push_back(st[k]);
    if (k >= pairs) continue;
    const Eigen::Vector3d& a = st[k].surface;
    const Eigen::Vector3d& b = st[(k + 1) % m].surface;
    // Enough stations that neither the distance nor the normal's turn between two exceeds its limit.
    const double turn = std::acos(std::clamp(st[k].normal.dot(st[(k + 1) % m].normal), -1.0, 1.0));
    const int n = static_cast<int>(std::max(std::ceil((b - a).norm() / spacing), std::ceil(turn / kMaxStationTurn))) - 1;
    const double ra = std::hypot(a.x(), a.y()), rb = std::hypot(b.x(), b.y());
    const double aza = std::atan2(a.y(), a.x());
    const double daz = std::remainder(std::atan2(b.y(), b.x()) - aza, kTwoPi);
    for (int j = 1; j <= n; ++j) {
      const double f = double(j) / (n + 1);
      const double az = aza + f * daz, r = ra + f * (rb - ra), z = a.z() + f * (b.z() - a.z());
      // In a scan gap the model's surface (without a model no station: the curve bridges the gap).
      if (auto s = surface_station(Eigen::Vector3d(r * std::cos(az), r * std::sin(az), z), probe, model)) out.push_back(*s);
    }
  }
  return out;
}

class Builder {
 public:
  Builder(const PlanParams& p, Path& path) : p_(p), path_(path) {}

  bool empty() const { return path_.targets.empty(); }
  const Target& last() const { return path_.targets.back(); }
  const Eigen::Vector3d& last_x() const { return last_x_; }
  bool has_x() const { return has_x_; }
  const Eigen::Vector3d& last_tangent() const { return last_tangent_; }

  Target make(const Eigen::Vector3d& q, const Eigen::Matrix3d& r, TargetKind kind, int layer, int region) const {
    Target t;
    t.position = q;
    t.orientation = Eigen::Quaterniond(r).normalized();
    if (t.orientation.w() < 0) t.orientation.coeffs() *= -1;  // canonical sign: w >= 0
    t.focus = q + p_.focal_mm * r.col(2);
    t.kind = kind;
    t.layer = layer;
    t.region = region;
    return t;
  }

  void push(Target t, const Eigen::Vector3d& tangent) {
    last_x_ = t.orientation.toRotationMatrix().col(0);
    has_x_ = true;
    if (tangent.norm() > 0) last_tangent_ = tangent.normalized();
    path_.targets.push_back(std::move(t));
  }

  /// Laser-off connection from the last target to pose (q1, r1) arriving along t1 (eq. 22).
  BSpline transition(const Eigen::Vector3d& q1, const Eigen::Matrix3d& r1, const Eigen::Vector3d& t1, int region) {
    const Target from = last();
    const Eigen::Vector3d q0 = from.position;
    const double speed = p_.transition_speed_factor * p_.travel_speed_mm_s;
    pending_speed_ = speed;
    pending_laser_ = false;
    if ((q1 - q0).norm() < 1e-6) return {};
    const BSpline c = transition_curve(q0, last_tangent_, q1, t1.normalized());
    const std::vector<double> us = sample_parameters(c, c.u_begin(), c.u_end(), p_.chord_tol_mm, p_.max_step_mm);
    const double total = arc_length(c, c.u_begin(), c.u_end());
    const Eigen::Quaterniond a = from.orientation, b(r1);
    for (std::size_t i = 1; i + 1 < us.size(); ++i) {
      const double f = total > 0 ? arc_length(c, c.u_begin(), us[i]) / total : 0.0;
      Target t = make(c.point(us[i]), a.slerp(f, b).normalized().toRotationMatrix(), TargetKind::transition,
                      from.layer, region);
      t.speed_mm_s = speed;
      push(std::move(t), c.derivative(us[i]));
    }
    return c;
  }

  /// The speed and laser state of the move that ends at the next target pushed by a layer.
  void set_pending(double speed, bool laser) {
    pending_speed_ = speed;
    pending_laser_ = laser;
  }
  double pending_speed() const { return pending_speed_; }
  bool pending_laser() const { return pending_laser_; }

 private:
  const PlanParams& p_;
  Path& path_;
  Eigen::Vector3d last_x_ = Eigen::Vector3d::UnitX();
  bool has_x_ = false;
  Eigen::Vector3d last_tangent_ = Eigen::Vector3d::UnitX();
  double pending_speed_ = 0;
  bool pending_laser_ = false;
};

}  // namespace

Pattern parse_pattern(const std::string& name) {
  if (name == "serpentine") return Pattern::serpentine;
  if (name == "one_way") return Pattern::one_way;
  throw Error(fmt::format("plan.pattern = '{}' is not a pattern (serpentine, one_way)", name));
}
UnscannedPolicy parse_unscanned(const std::string& name) {
  if (name == "skip") return UnscannedPolicy::skip;
  if (name == "refuse") return UnscannedPolicy::refuse;
  if (name == "revolve") return UnscannedPolicy::revolve;
  throw Error(fmt::format("plan.unscanned = '{}' is not a policy (skip, refuse, revolve)", name));
}
std::string unscanned_name(UnscannedPolicy p) {
  return p == UnscannedPolicy::skip ? "skip" : p == UnscannedPolicy::refuse ? "refuse" : "revolve";
}
std::string pattern_name(Pattern p) { return p == Pattern::serpentine ? "serpentine" : "one_way"; }
LayerOrder parse_layer_order(const std::string& name) {
  if (name == "base_to_apex") return LayerOrder::base_to_apex;
  if (name == "apex_to_base") return LayerOrder::apex_to_base;
  throw Error(fmt::format("plan.order = '{}' is not a layer order (base_to_apex, apex_to_base)", name));
}
std::string layer_order_name(LayerOrder o) { return o == LayerOrder::base_to_apex ? "base_to_apex" : "apex_to_base"; }

std::string target_kind_name(TargetKind k) {
  switch (k) {
    case TargetKind::clean: return "clean";
    case TargetKind::transition: return "transition";
    case TargetKind::approach: return "approach";
    case TargetKind::retract: return "retract";
  }
  return "clean";
}

bool AzimuthRange::full() const { return end - begin >= kTwoPi - 1e-9; }

void validate(const PlanParams& p) {
  require(std::isfinite(p.focal_mm) && p.focal_mm > 0, "tool.focal_mm", p.focal_mm, "must be > 0");
  require(std::isfinite(p.travel_speed_mm_s) && p.travel_speed_mm_s > 0, "plan.travel_speed_mm_s",
          p.travel_speed_mm_s, "must be > 0");
  require(std::isfinite(p.transition_speed_factor) && p.transition_speed_factor > 0 && p.transition_speed_factor <= 1,
          "plan.transition_speed_factor", p.transition_speed_factor, "must be in (0, 1]");
  require(std::isfinite(p.approach_mm) && p.approach_mm >= 0, "plan.approach_mm", p.approach_mm, "must be >= 0");
  require(std::isfinite(p.chord_tol_mm) && p.chord_tol_mm > 0, "plan.chord_tol_mm", p.chord_tol_mm, "must be > 0");
  require(std::isfinite(p.max_step_mm) && p.max_step_mm > 0, "plan.max_step_mm", p.max_step_mm, "must be > 0");
  require(std::isfinite(p.station_spacing_mm) && p.station_spacing_mm > 0, "plan.station_spacing_mm",
          p.station_spacing_mm, "must be > 0");
  require(std::isfinite(p.bridge_gap_mm) && p.bridge_gap_mm >= 0 && p.bridge_gap_mm <= 1000, "plan.bridge_gap_mm",
          p.bridge_gap_mm, "must be in [0, 1000] mm");
  require(std::isfinite(p.touch_up_min_mm2) && p.touch_up_min_mm2 >= 0 && p.touch_up_min_mm2 <= 1e6, "plan.touch_up_min_mm2",
          p.touch_up_min_mm2, "must be in [0, 1e6] mm2");
  require(p.touch_up_rounds >= 1 && p.touch_up_rounds <= 10, "plan.touch_up_rounds", static_cast<double>(p.touch_up_rounds),
          "must be in [1, 10]");
  require(p.points.normal_k >= 3, "plan.normal_k", static_cast<double>(p.points.normal_k), "must be >= 3");
  validate(p.process);
}

Plan plan_path(const PointCloud& part_cloud, const NeighbourIndex& index, const Slices& slices,
               const PlanParams& params, const std::vector<AzimuthRange>& regions) {
  validate(params);
  return plan_from_points(cleaning_points(part_cloud, index, slices, params.points), part_cloud, index, slices, params,
                          regions);
}

void update_metrics(Plan& plan) {
  // Times along the focal-point path (module comment of process.hpp).
  PlanMetrics& m = plan.metrics;
  m = PlanMetrics{};
  std::vector<char> cleaned(plan.points.size(), 0);
  for (const LayerPlan& lp : plan.layers)
    for (int i : lp.points) cleaned[static_cast<std::size_t>(i)] = 1;
  double area = 0, corr_sum = 0;
  for (std::size_t i = 0; i < plan.points.size(); ++i) {
    if (cleaned[i]) area += plan.points[i].area_mm2;
    m.max_correction_mm = std::max(m.max_correction_mm, std::fabs(plan.points[i].correction_mm));
    corr_sum += std::fabs(plan.points[i].correction_mm);
  }
  m.mean_correction_mm = plan.points.empty() ? 0.0 : corr_sum / static_cast<double>(plan.points.size());
  m.surface_area_m2 = area * 1e-6;
  const auto& ts = plan.path.targets;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const Target& t = ts[i];
    double move = 0;
    if (i > 0 && t.region == ts[i - 1].region) {
      const double d = (t.focus - ts[i - 1].focus).norm();
      move = t.speed_mm_s > 0 ? d / t.speed_mm_s : 0.0;
      if (t.laser) m.clean_length_mm += d, m.clean_time_s += move;
    }
    m.cycle_time_s += move + t.dwell_s;
    m.clean_time_s += t.dwell_s;
    if (t.kind == TargetKind::clean) ++m.clean_targets;
  }
  m.targets = ts.size();
  m.ideal_area_rate_m2_per_h = plan.rates.area_rate_mm2_s * 1e-6 * 3600;
  m.efficiency_m2_per_h = m.cycle_time_s > 0 ? m.surface_area_m2 / (m.cycle_time_s / 3600) : 0.0;
  m.utilisation = m.cycle_time_s > 0 ? m.clean_time_s / m.cycle_time_s : 0.0;
  m.cell_cycle_time_s = m.cycle_time_s;
}

Plan plan_from_points(std::vector<CleaningPoint> points, const PointCloud& part_cloud, const NeighbourIndex& index,
                      const Slices& slices, const PlanParams& params, const std::vector<AzimuthRange>& regions_in) {
  validate(params);
  const SurfaceProbe probe(part_cloud, index, params.points);
  if (points.empty()) fail("no slice has a cleaning point: nothing to plan");
  Plan plan;
  plan.points = std::move(points);
  // With the part's surface model, every pose sits on it: the cleaning points too (the probe's
  // quadric of ~60 noisy points tilts a normal by a few tenths of a degree, which the focal distance
  // turns into millimetres between stations: 2.2 mm inside the part near an ogive's tip, measured).
  if (params.model) {
    for (CleaningPoint& cp : plan.points) {
      // Focus layering: the ring at the height the layering placed it (segment/layers.hpp), not
      // at the slice centroid (which a band's curvature and its few sectors near the apex pull
      // inwards and down: a one-sector cap's centroid is on the axis), at the centroid's azimuth.
      // Deviation from the paper.
      const Layer* ring = cp.layer >= 0 && static_cast<std::size_t>(cp.layer) < slices.layers.size() &&
                                  std::isfinite(slices.layers[static_cast<std::size_t>(cp.layer)].ring_z)
                              ? &slices.layers[static_cast<std::size_t>(cp.layer)]
                              : nullptr;
      Eigen::Vector3d q = cp.point;
      double ring_az = 0;
      if (ring) {
        const Eigen::Vector3d by =
            std::hypot(cp.centroid.x(), cp.centroid.y()) > 1e-6 ? cp.centroid : params.model->project(cp.point).point;
        ring_az = std::atan2(by.y(), by.x());
        q = Eigen::Vector3d(ring->ring_r * std::cos(ring_az), ring->ring_r * std::sin(ring_az), ring->ring_z);
      }
      const SurfaceModel::Projection mp = params.model->project(q);
      cp.point = mp.point;
      cp.normal = mp.normal;
      double az = ring ? ring_az : std::atan2(cp.point.y(), cp.point.x());
      if (az < 0) az += kTwoPi;
      cp.correction_mm = (cp.point - cp.centroid).dot(cp.normal);
      cp.azimuth = az;
    }
  }
  // Focus layering: a ring near the apex has one to a few slices (n = ceil(W / w)), so most of its
  // azimuth has no cleaning point, and an angular region holding none of them would get no arc
  // there at all (the demo's top two rings lost 23-32 % that way). Points are added on the model
  // at the ring's height, no more than kMaxRingGap apart, where the scan measured the surface (so
  // that plan.unscanned still cuts the ring over what it did not). They have no slice (-1).
  if (params.model && params.process.mode == CleaningMode::continuous) {  // (step mode: fields at the slices)
    constexpr double kMaxRingGap = 10 * std::numbers::pi / 180;
    const std::size_t given = plan.points.size();
    for (const Layer& L : slices.layers) {
      if (!std::isfinite(L.ring_z) || L.ring_r < 1.0) continue;
      std::vector<double> az;
      for (std::size_t i = 0; i < given; ++i)
        if (plan.points[i].layer == L.index) az.push_back(plan.points[i].azimuth);
      if (az.empty()) continue;
      std::sort(az.begin(), az.end());
      for (std::size_t k = 0; k < az.size(); ++k) {
        const double a0 = az[k], gap = (k + 1 < az.size() ? az[k + 1] : az.front() + kTwoPi) - a0;
        const int add = static_cast<int>(std::ceil(gap / kMaxRingGap - 1e-9)) - 1;
        for (int j = 1; j <= add; ++j) {
          double a = a0 + gap * j / (add + 1);
          if (a >= kTwoPi) a -= kTwoPi;
          const SurfaceModel::Projection mp =
              params.model->project(Eigen::Vector3d(L.ring_r * std::cos(a), L.ring_r * std::sin(a), L.ring_z));
          if (!params.model->measured(mp)) continue;
          CleaningPoint cp;
          cp.slice = -1, cp.layer = L.index, cp.sector = -1;
          cp.centroid = cp.point = mp.point;
          cp.normal = mp.normal;
          cp.azimuth = a;
          plan.points.push_back(cp);
        }
      }
    }
  }
  plan.rates = process_rates(params.process);
  plan.notes = plan.rates.notes;
  const bool step_mode = params.process.mode == CleaningMode::step;
  const double L = params.focal_mm;
  const double field_dwell = params.process.line_mm * params.process.field_w_mm / plan.rates.area_rate_mm2_s;
  const double clean_speed = step_mode ? params.travel_speed_mm_s : plan.rates.tcp_speed_mm_s;

  std::vector<AzimuthRange> regions = regions_in;
  if (regions.empty()) regions.push_back({0.0, kTwoPi});

  int n_layers = 0;
  for (const auto& cp : plan.points) n_layers = std::max(n_layers, cp.layer + 1);
  n_layers = std::max(n_layers, static_cast<int>(slices.layers.size()));
  std::vector<int> layer_order(static_cast<std::size_t>(n_layers));
  for (int i = 0; i < n_layers; ++i) layer_order[static_cast<std::size_t>(i)] = i;
  if (params.order == LayerOrder::apex_to_base) std::reverse(layer_order.begin(), layer_order.end());

  for (std::size_t ri = 0; ri < regions.size(); ++ri) {
    const AzimuthRange& reg = regions[ri];
    const int region = static_cast<int>(ri);
    Builder b(params, plan.path);
    const std::size_t region_first = plan.path.targets.size();
    bool reversed = false;
    bool first_layer = true;
    double prev_end_az = reg.begin;
    for (int layer : layer_order) {
      // The cleaning points of this layer inside the region, by azimuth from the region start.
      std::vector<int> idx;
      for (std::size_t i = 0; i < plan.points.size(); ++i) {
        const CleaningPoint& cp = plan.points[i];
        if (cp.layer != layer) continue;
        const double a = wrap_from(cp.azimuth, reg.begin);
        if (reg.full() || a < reg.end) idx.push_back(static_cast<int>(i));
      }
      if (idx.empty()) continue;
      // The layer's own range: the region, or (skip) the scanned arc of a ring (plan.hpp).
      AzimuthRange lr = reg;
      if (reg.full() && params.model && params.unscanned == UnscannedPolicy::skip && idx.size() >= 2) {
        std::vector<int> by_az = idx;
        std::stable_sort(by_az.begin(), by_az.end(), [&](int x, int y) {
          return plan.points[static_cast<std::size_t>(x)].azimuth < plan.points[static_cast<std::size_t>(y)].azimuth;
        });
        std::size_t gi = 0;  // the largest azimuth gap follows by_az[gi]
        double gap = -1;
        for (std::size_t k = 0; k < by_az.size(); ++k) {
          const double a0 = plan.points[static_cast<std::size_t>(by_az[k])].azimuth;
          const double a1 = plan.points[static_cast<std::size_t>(by_az[(k + 1) % by_az.size()])].azimuth;
          const double d = k + 1 < by_az.size() ? a1 - a0 : a1 + kTwoPi - a0;
          if (d > gap + 1e-12) gap = d, gi = k;
        }
        const CleaningPoint& ga = plan.points[static_cast<std::size_t>(by_az[gi])];
        const CleaningPoint& gb = plan.points[static_cast<std::size_t>(by_az[(gi + 1) % by_az.size()])];
        // Probe the model across the gap every ~10 mm of arc: most of it unscanned -> cut there.
        const double rad = 0.5 * (std::hypot(ga.point.x(), ga.point.y()) + std::hypot(gb.point.x(), gb.point.y()));
        const int probes = std::max(3, static_cast<int>(gap * rad / 10));
        int unscanned = 0;
        for (int k = 1; k < probes; ++k) {
          const double f = double(k) / probes;
          const double az = ga.azimuth + f * gap;
          const Eigen::Vector3d q(rad * std::cos(az), rad * std::sin(az), ga.point.z() + f * (gb.point.z() - ga.point.z()));
          const SurfaceModel::Projection mp = params.model->project(q);
          if (!params.model->measured(mp.point)) ++unscanned;
        }
        if (gap * rad > params.bridge_gap_mm && unscanned * 2 >= probes - 1) {
          auto half_width = [&](const CleaningPoint& cp) {
            if (cp.slice >= 0 && static_cast<std::size_t>(cp.slice) < slices.slices.size()) {
              const Slice& sl = slices.slices[static_cast<std::size_t>(cp.slice)];
              return 0.5 * (sl.angle_max - sl.angle_min);
            }
            return 0.0;
          };
          const double begin = gb.azimuth - std::min(half_width(gb), 0.25 * gap);
          double end = ga.azimuth + std::min(half_width(ga), 0.25 * gap);
          end = wrap_from(end, begin);
          if (end <= begin) end += kTwoPi;
          lr = AzimuthRange{begin, end};
          ++plan.arcs_from_unscanned;
        }
      }
      std::stable_sort(idx.begin(), idx.end(), [&](int x, int y) {
        return wrap_from(plan.points[static_cast<std::size_t>(x)].azimuth, lr.begin) <
               wrap_from(plan.points[static_cast<std::size_t>(y)].azimuth, lr.begin);
      });
      LayerPlan lp;
      lp.layer = layer;
      lp.region = region;
      lp.closed = lr.full();
      lp.reversed = reversed;

      // Stations in travel order.
      std::vector<Station> st;
      auto station_of = [&](int i) {
        const CleaningPoint& cp = plan.points[static_cast<std::size_t>(i)];
        return Station{cp.point, cp.normal, cp.slice};
      };
      if (lp.closed) {
        // Start at the point nearest in azimuth to where the previous layer ended.
        std::size_t s = 0;
        double best = 1e300;
        for (std::size_t k = 0; k < idx.size(); ++k) {
          double d = std::fabs(wrap_from(plan.points[static_cast<std::size_t>(idx[k])].azimuth, prev_end_az) - prev_end_az);
          d = std::min(d, kTwoPi - d);
          if (d < best - 1e-12) best = d, s = k;
        }
        for (std::size_t k = 0; k < idx.size(); ++k) {
          const std::size_t j = reversed ? (s + idx.size() - k) % idx.size() : (s + k) % idx.size();
          lp.points.push_back(idx[j]);
          st.push_back(station_of(idx[j]));
        }
      } else {
        for (int i : idx) lp.points.push_back(i);
        for (int i : idx) st.push_back(station_of(i));
        // Region borders: the end cleaning poses turned about the axis to the border azimuths.
        const CleaningPoint& f = plan.points[static_cast<std::size_t>(idx.front())];
        const CleaningPoint& l = plan.points[static_cast<std::size_t>(idx.back())];
        double da0 = lr.begin - wrap_from(f.azimuth, lr.begin);
        double da1 = lr.end - wrap_from(l.azimuth, lr.begin);
        // A border station closer than half a station spacing to the end cleaning point would kink the
        // curve (two tool points a few mm apart whose normals differ by noise): it goes half a spacing
        // past the end point instead, into the next region (a little overlap rather than a gap).
        const double min_da_f = 0.5 * params.station_spacing_mm / std::max(std::hypot(f.point.x(), f.point.y()), 1.0);
        const double min_da_l = 0.5 * params.station_spacing_mm / std::max(std::hypot(l.point.x(), l.point.y()), 1.0);
        if (std::fabs(da0) > 1e-6 && -da0 < min_da_f) da0 = -min_da_f;
        if (std::fabs(da1) > 1e-6 && da1 < min_da_l) da1 = min_da_l;
        if (std::fabs(da0) > 1e-6) {
          // In a scan gap, the model's surface there, or without a model the end pose turned about
          // the axis (exact for a surface of revolution).
          const auto s = surface_station(rot_z(da0) * f.point, probe, params.model);
          st.insert(st.begin(), s ? *s : Station{rot_z(da0) * f.point, rot_z(da0) * f.normal, -1});
        }
        if (std::fabs(da1) > 1e-6) {
          const auto s = surface_station(rot_z(da1) * l.point, probe, params.model);
          st.push_back(s ? *s : Station{rot_z(da1) * l.point, rot_z(da1) * l.normal, -1});
        }
        if (reversed) {
          std::reverse(st.begin(), st.end());
          std::reverse(lp.points.begin(), lp.points.end());
        }
      }

      if (!(lp.closed ? st.size() < 3 : st.size() < 2)) st = densify(st, lp.closed, params.station_spacing_mm, probe, params.model);

      // Tool points (eq. 18).
      std::vector<Eigen::Vector3d> q;
      for (const Station& s : st) q.push_back(s.surface + L * s.normal.normalized());
      double min_gap = 1e300;
      for (std::size_t k = 0; k + 1 < q.size(); ++k) min_gap = std::min(min_gap, (q[k + 1] - q[k]).norm());
      if (lp.closed && q.size() >= 2) min_gap = std::min(min_gap, (q.front() - q.back()).norm());
      lp.stepped = (lp.closed ? q.size() < 3 : q.size() < 2) || min_gap < 1.0;
      if (lp.stepped && !lp.closed) {
        // Drop the border stations: a stepped layer dwells at its cleaning points only.
        std::vector<Station> keep;
        for (const Station& s : st)
          if (s.slice >= 0) keep.push_back(s);
        st = keep;
        q.clear();
        for (const Station& s : st) q.push_back(s.surface + L * s.normal.normalized());
      }

      if (lp.stepped) {
        // Stop and dwell at each point (module comment).
        for (std::size_t k = 0; k < st.size(); ++k) {
          const Eigen::Vector3d az_dir(-st[k].surface.y(), st[k].surface.x(), 0.0);
          const Eigen::Vector3d travel = (reversed ? -1.0 : 1.0) * az_dir;
          const Eigen::Vector3d px = b.last_x();
          const Eigen::Matrix3d r = tool_frame(st[k].normal, travel, b.has_x() ? &px : nullptr);
          if (first_layer && k == 0) {
            Target a = b.make(q[k] - params.approach_mm * r.col(2), r, TargetKind::approach, layer, region);
            a.speed_mm_s = params.travel_speed_mm_s;
            a.fine = true;
            b.push(std::move(a), r.col(0));
            b.set_pending(params.travel_speed_mm_s, false);
          } else if (k == 0) {
            lp.entry = b.transition(q[k], r, r.col(0), region);
          }
          if (k == 0) lp.first_target = plan.path.targets.size();
          Target t = b.make(q[k], r, TargetKind::clean, layer, region);
          t.slice = st[k].slice;
          t.speed_mm_s = k == 0 ? b.pending_speed() : params.travel_speed_mm_s;
          t.laser = false;
          t.fine = true;
          t.dwell_s = field_dwell;
          b.push(std::move(t), r.col(0));
        }
      } else {
        std::vector<double> us;
        lp.curve = lp.closed ? interpolate_closed(q, &us) : interpolate(q, 3, &us);
        const BSpline& c = lp.curve;
        if (lp.closed) us.push_back(c.u_end());  // the ring returns to its start
        std::vector<Eigen::Matrix3d> frames;
        for (std::size_t k = 0; k < us.size(); ++k) {
          const Station& s = st[k % st.size()];
          const Eigen::Vector3d px = frames.empty() ? b.last_x() : Eigen::Vector3d(frames.back().col(0));
          const bool have = !frames.empty() || b.has_x();
          frames.push_back(tool_frame(s.normal, ring_travel(s.surface, c.derivative(us[k])), have ? &px : nullptr));
        }
        const std::size_t spans = lp.closed && step_mode ? us.size() - 2 : us.size() - 1;
        // Entry: approach (first layer of the region) or transition (eq. 22).
        if (first_layer) {
          Target a = b.make(q[0] - params.approach_mm * frames[0].col(2), frames[0], TargetKind::approach, layer, region);
          a.speed_mm_s = params.travel_speed_mm_s;
          a.fine = true;
          b.push(std::move(a), c.derivative(us[0]));
          b.set_pending(params.travel_speed_mm_s, false);
        } else {
          lp.entry = b.transition(q[0], frames[0], c.derivative(us[0]), region);
        }
        lp.first_target = plan.path.targets.size();
        Target t0 = b.make(q[0], frames[0], TargetKind::clean, layer, region);
        t0.slice = st[0].slice;
        t0.speed_mm_s = b.pending_speed();
        t0.laser = false;
        if (step_mode) t0.fine = true, t0.dwell_s = st[0].slice >= 0 ? field_dwell : 0.0;
        b.push(std::move(t0), c.derivative(us[0]));
        for (std::size_t k = 0; k < spans; ++k) {
          const std::vector<double> su = sample_parameters(c, us[k], us[k + 1], params.chord_tol_mm, params.max_step_mm);
          const Eigen::Quaterniond qa(frames[k]), qb(frames[k + 1]);
          for (std::size_t m = 1; m < su.size(); ++m) {
            const bool at_point = m + 1 == su.size();
            const double f = (su[m] - us[k]) / (us[k + 1] - us[k]);
            const Eigen::Matrix3d r = at_point ? frames[k + 1] : Eigen::Matrix3d(qa.slerp(f, qb).normalized().toRotationMatrix());
            Target t = b.make(c.point(su[m]), r, TargetKind::clean, layer, region);
            t.speed_mm_s = clean_speed;
            t.laser = !step_mode;
            if (at_point) {
              const Station& s = st[(k + 1) % st.size()];
              const bool ring_end = lp.closed && k + 1 == us.size() - 1;
              t.slice = ring_end ? -1 : s.slice;  // the ring's return to its start is not a new cleaning point
              if (step_mode && s.slice >= 0 && !ring_end) t.fine = true, t.dwell_s = field_dwell;
            }
            b.push(std::move(t), c.derivative(su[m]));
          }
        }
      }
      lp.end_target = plan.path.targets.size();
      prev_end_az = std::atan2(b.last().focus.y(), b.last().focus.x());
      plan.layers.push_back(lp);
      first_layer = false;
      if (params.pattern == Pattern::serpentine) reversed = !reversed;
    }
    if (plan.path.targets.size() > region_first) {
      Target r = lifted(plan.path.targets.back(), params.approach_mm, TargetKind::retract, params.travel_speed_mm_s);
      r.fine = true;
      plan.path.targets.push_back(r);
    }
  }

  // Skip: no laser over surface the scan did not measure (plan.hpp, UnscannedPolicy).
  if (params.model && params.unscanned == UnscannedPolicy::skip)
    plan.unscanned_off_targets += plan_detail::laser_off_over_unscanned(plan.path, *params.model);

  update_metrics(plan);
  if (regions.size() > 1)
    plan.notes.push_back(fmt::format("{} regions: cycle_time_s is the robot's; cell_cycle_time_s adds the moves and "
                                     "part turns between them (robot.turn_time_s)",
                                     regions.size()));
  return plan;
}

}  // namespace cleanpath
