// Placement search: screening by per-target inverse kinematics, verification by plan_regions.
#include "cleanpath/robot/placement.hpp"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <map>
#include <numbers>
#include <set>
#include <tuple>

#include "cleanpath/core/error.hpp"
#include "robot/pose.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/yaml_keys.hpp"
#include "cleanpath/robot/calibration.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2 * kPi;
constexpr double kDeg = kPi / 180;
constexpr int kConfigs = 8;
/// Margins beyond this buy nothing in the ranking (degrees).
constexpr double kMarginCapDeg = 30;

using robot_detail::pose_of;
using robot_detail::rot_z;

/// One target's screen at one pose: which arm configurations reach it, and for each the best
/// solution's |J5| and limit margin (degrees; the solution with the largest min of the two).
struct PoseScreen {
  std::uint8_t mask = 0;
  std::array<float, kConfigs> j5{}, margin{};
};

struct Screener {
  const RobotModel& model;
  Eigen::Isometry3d tcp_to_flange;
  std::vector<double> rolls;
  double min_j5 = 0;  // rad

  PoseScreen at(const Eigen::Isometry3d& tcp) const {
    PoseScreen s;
    std::array<double, kConfigs> best;
    best.fill(-1e300);
    for (const double roll : rolls) {
      const auto branches = inverse_branches(model, tcp * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) * tcp_to_flange);
      for (int c = 0; c < kConfigs; ++c) {
        const auto& b = branches[static_cast<std::size_t>(c)];
        if (!b) continue;
        const Joints& q = *b;
        if (std::abs(q[4]) < min_j5) continue;
        double m = 1e300;
        bool ok = true;
        for (int j : {0, 1, 2, 4}) {
          const double d = std::min(q[j] - model.lower[j], model.upper[j] - q[j]);
          ok = ok && d >= 0;
          m = std::min(m, d);
        }
        // J4 and J6 on their best turn (their ranges exceed one revolution).
        for (int j : {3, 5}) {
          double bj = -1;
          for (int t = -2; t <= 2; ++t) {
            const double a = q[j] + kTwoPi * t;
            if (a >= model.lower[j] && a <= model.upper[j]) bj = std::max(bj, std::min(a - model.lower[j], model.upper[j] - a));
          }
          ok = ok && bj >= 0;
          m = std::min(m, bj);
        }
        if (!ok) continue;
        const double j5 = std::abs(q[4]) / kDeg, md = m / kDeg;
        const double score = std::min(j5, md);
        if (score > best[static_cast<std::size_t>(c)]) {
          best[static_cast<std::size_t>(c)] = score;
          s.mask = static_cast<std::uint8_t>(s.mask | (1u << c));
          s.j5[static_cast<std::size_t>(c)] = static_cast<float>(j5);
          s.margin[static_cast<std::size_t>(c)] = static_cast<float>(md);
        }
      }
    }
    return s;
  }
};

Screener make_screener(const RobotSetup& setup) {
  const RobotModel& model = robot_model(setup.model);
  return Screener{model, setup.flange_to_tcp.inverse(), roll_samples(setup.reach), setup.reach.min_j5_deg * kDeg};
}

/// The screen of `targets` (part frame) at part_to_robot, region counts 1..max_regions.
PlacementScreen screen_with(const Screener& sc, const std::vector<const Target*>& targets, int max_regions,
                            const Eigen::Isometry3d& part_to_robot) {
  PlacementScreen out;
  if (targets.empty()) return out;
  const Eigen::Vector3d base_in_part = part_to_robot.inverse() * Eigen::Vector3d::Zero();
  const double facing = std::atan2(base_in_part.y(), base_in_part.x());
  std::vector<double> phi(targets.size());
  for (std::size_t i = 0; i < targets.size(); ++i) phi[i] = std::atan2(targets[i]->focus.y(), targets[i]->focus.x());
  for (int n = 1; n <= max_regions; ++n) {
    const double w = kTwoPi / n;
    const bool last = n == max_regions;
    // Per region: configurations serving all its targets so far, counts per configuration, minima.
    std::vector<std::uint8_t> mask(static_cast<std::size_t>(n), 0xff);
    std::vector<std::array<int, kConfigs>> count(static_cast<std::size_t>(n));
    std::vector<std::array<double, kConfigs>> j5(static_cast<std::size_t>(n)), mg(static_cast<std::size_t>(n));
    for (std::size_t k = 0; k < static_cast<std::size_t>(n); ++k) count[k].fill(0), j5[k].fill(1e300), mg[k].fill(1e300);
    std::vector<std::size_t> members(static_cast<std::size_t>(n), 0);
    bool failed = false;
    for (std::size_t i = 0; i < targets.size(); ++i) {
      std::size_t k = 0;
      double turn = 0;
      if (n > 1) {
        double rel = std::fmod(phi[i] - (facing - w / 2), kTwoPi);
        if (rel < 0) rel += kTwoPi;
        k = std::min(static_cast<std::size_t>(n - 1), static_cast<std::size_t>(rel / w));
        turn = std::remainder(-static_cast<double>(k) * w, kTwoPi);
      }
      const PoseScreen s = sc.at(part_to_robot * rot_z(turn) * pose_of(*targets[i]));
      ++members[k];
      mask[k] &= s.mask;
      for (int c = 0; c < kConfigs; ++c) {
        if (!(s.mask & (1u << c))) continue;
        const auto cc = static_cast<std::size_t>(c);
        ++count[k][cc];
        j5[k][cc] = std::min(j5[k][cc], double(s.j5[cc]));
        mg[k][cc] = std::min(mg[k][cc], double(s.margin[cc]));
      }
      if (mask[k] == 0 && !last) {
        failed = true;  // this count cannot pass; the next one is tried
        break;
      }
    }
    if (!failed) {
      bool all = true;
      for (std::size_t k = 0; k < mask.size(); ++k) all = all && (members[k] == 0 || mask[k] != 0);
      if (all || last) {
        // Reachable: per region the configuration reaching most targets (then the best margin).
        std::size_t reached = 0;
        double minj5 = 1e300, minmg = 1e300;
        for (std::size_t k = 0; k < mask.size(); ++k) {
          if (members[k] == 0) continue;
          int bc = -1;
          for (int c = 0; c < kConfigs; ++c) {
            const auto cc = static_cast<std::size_t>(c);
            if (count[k][cc] == 0) continue;
            if (bc < 0) {
              bc = c;
              continue;
            }
            const auto bb = static_cast<std::size_t>(bc);
            const double s = std::min(j5[k][cc], mg[k][cc]), sb = std::min(j5[k][bb], mg[k][bb]);
            if (count[k][cc] > count[k][bb] || (count[k][cc] == count[k][bb] && s > sb)) bc = c;
          }
          if (bc < 0) continue;
          reached += static_cast<std::size_t>(count[k][static_cast<std::size_t>(bc)]);
          minj5 = std::min(minj5, j5[k][static_cast<std::size_t>(bc)]);
          minmg = std::min(minmg, mg[k][static_cast<std::size_t>(bc)]);
        }
        out.regions = all ? n : 0;
        out.reachable_fraction = double(reached) / double(targets.size());
        out.min_j5_deg = minj5 > 1e299 ? 0 : minj5;
        out.min_limit_margin_deg = minmg > 1e299 ? 0 : minmg;
        return out;
      }
    }
  }
  return out;
}

/// Every `stride`-th target, spread evenly over the path (all when sample is 0 or larger).
std::vector<const Target*> subsample(const std::vector<Target>& ts, std::size_t sample) {
  std::vector<const Target*> out;
  if (ts.empty()) return out;
  const std::size_t n = sample == 0 || sample >= ts.size() ? ts.size() : sample;
  out.reserve(n);
  for (std::size_t k = 0; k < n; ++k) out.push_back(&ts[(k * ts.size()) / n]);
  return out;
}

/// The screened targets: the sample, and each lifted by lift_mm along its tool axis (the head moved
/// back from the part, as the approach, retract and the touch-up pass's transits move it: a
/// placement at the very edge of the reach fails those laser-off moves).
std::vector<Target> screened_targets(const std::vector<Target>& ts, std::size_t sample, double lift_mm) {
  std::vector<Target> out;
  for (const Target* t : subsample(ts, sample)) {
    out.push_back(*t);
    if (lift_mm > 0) {
      Target l = *t;
      l.focus = t->focus - lift_mm * t->tool_axis();
      l.position = t->position - lift_mm * t->tool_axis();
      out.push_back(l);
    }
  }
  return out;
}

std::vector<const Target*> pointers(const std::vector<Target>& ts) {
  std::vector<const Target*> out;
  for (const Target& t : ts) out.push_back(&t);
  return out;
}

double margin_score(double j5, double mg) { return std::min(j5, mg); }

/// The ranking's key (smaller is better): see the header; among equals the verified cycle, then the
/// raw margin, then the placement's numbers decide (better()).
auto rank_key(const PlacementCandidate& c, double min_margin) {
  const double capped = std::floor(std::min(margin_score(c.min_j5_deg, c.min_limit_margin_deg), kMarginCapDeg));
  const bool full = c.full_reach();
  const bool thin = c.min_limit_margin_deg < min_margin;
  return std::make_tuple(-static_cast<int>(c.level), !full, thin, full ? c.regions : 1000, -c.reachable_fraction,
                         c.laser_on_jumps, -capped);
}

bool better(const PlacementCandidate& a, const PlacementCandidate& b, bool turntable, double min_margin) {
  const auto ka = rank_key(a, min_margin), kb = rank_key(b, min_margin);
  if (ka != kb) return ka < kb;
  if (a.verified() && b.verified()) {
    const double ca = turntable ? a.cycle_turntable_s : a.cycle_manual_s;
    const double cb = turntable ? b.cycle_turntable_s : b.cycle_manual_s;
    if (std::abs(ca - cb) > 1.0) return ca < cb;
  }
  const double sa = margin_score(a.min_j5_deg, a.min_limit_margin_deg), sb = margin_score(b.min_j5_deg, b.min_limit_margin_deg);
  if (sa != sb) return sa > sb;
  const Placement &pa = a.placement, &pb = b.placement;
  return std::make_tuple(pa.distance_mm, pa.height_mm, pa.psi_deg, pa.azimuth_deg) <
         std::make_tuple(pb.distance_mm, pb.height_mm, pb.psi_deg, pb.azimuth_deg);
}

void take_screen(PlacementCandidate& c) {
  c.level = PlacementLevel::target_screen;
  c.regions = c.screen.regions;
  c.reachable_fraction = c.screen.reachable_fraction;
  c.min_j5_deg = c.screen.min_j5_deg;
  c.min_limit_margin_deg = c.screen.min_limit_margin_deg;
  c.jumps = c.laser_on_jumps = 0;
}

/// The path screen of n regions: solve_path on the unsplit targets split by region (see the header).
struct PathScreen {
  double reachable_fraction = 0, min_j5_deg = 0, min_limit_margin_deg = 0;
  int jumps = 0, laser_on_jumps = 0;
  bool full() const { return reachable_fraction >= 1.0 && laser_on_jumps == 0; }
};

PathScreen path_screen(const std::vector<Target>& ts, const RobotSetup& setup, const RobotModel& model,
                       const Eigen::Isometry3d& part_to_robot, int n) {
  PathScreen out;
  const Eigen::Vector3d base_in_part = part_to_robot.inverse() * Eigen::Vector3d::Zero();
  const double facing = std::atan2(base_in_part.y(), base_in_part.x());
  const double w = kTwoPi / n;
  std::vector<std::vector<std::size_t>> members(static_cast<std::size_t>(n));
  for (std::size_t i = 0; i < ts.size(); ++i) {
    std::size_t k = 0;
    if (n > 1) {
      double rel = std::fmod(std::atan2(ts[i].focus.y(), ts[i].focus.x()) - (facing - w / 2), kTwoPi);
      if (rel < 0) rel += kTwoPi;
      k = std::min(static_cast<std::size_t>(n - 1), static_cast<std::size_t>(rel / w));
    }
    members[k].push_back(i);
  }
  std::size_t reached = 0;
  double j5 = 1e300, mg = 1e300;
  for (std::size_t k = 0; k < members.size(); ++k) {
    const auto& idx = members[k];
    if (idx.empty()) continue;
    const Eigen::Isometry3d to_base = part_to_robot * rot_z(std::remainder(-static_cast<double>(k) * w, kTwoPi));
    std::vector<Eigen::Isometry3d> poses;
    std::vector<bool> laser;
    poses.reserve(idx.size());
    for (std::size_t j = 0; j < idx.size(); ++j) {
      poses.push_back(to_base * pose_of(ts[idx[j]]));
      // A move bridging other regions' targets is a transition of the region plan: laser off.
      laser.push_back(ts[idx[j]].laser && j > 0 && idx[j - 1] + 1 == idx[j]);
    }
    const ReachResult rr = solve_path(model, setup.flange_to_tcp, poses, setup.reach, laser);
    for (const TargetReach& t : rr.targets) reached += t.reachable ? 1 : 0;
    out.jumps += rr.jumps;
    out.laser_on_jumps += rr.laser_on_jumps;
    if (rr.configuration >= 0) j5 = std::min(j5, rr.min_j5_deg), mg = std::min(mg, rr.min_limit_margin_deg);
  }
  out.reachable_fraction = ts.empty() ? 0.0 : double(reached) / double(ts.size());
  out.min_j5_deg = j5 > 1e299 ? 0 : j5;
  out.min_limit_margin_deg = mg > 1e299 ? 0 : mg;
  return out;
}

/// Path-screens c for n from its per-target count (at least 1) up to `last`, stopping at the first
/// that passes; c takes the figures of that count, or of the best failing one.
void take_path_screen(PlacementCandidate& c, const std::vector<Target>& ts, const RobotSetup& setup, const RobotModel& model,
                      int first, int last) {
  // The choice plan_regions makes (robot/regions.hpp): the first count with every target reachable
  // and no joint jump at all, else the best (most reachable, fewest laser-on jumps, fewest jumps).
  std::optional<std::pair<int, PathScreen>> best;
  for (int n = first; n <= last; ++n) {
    const PathScreen ps = path_screen(ts, setup, model, c.part_to_robot, n);
    const auto key = [](const PathScreen& x) { return std::make_tuple(-x.reachable_fraction, x.laser_on_jumps, x.jumps); };
    if (!best || key(ps) < key(best->second)) best = {n, ps};
    if (ps.full() && ps.jumps == 0) break;
  }
  c.level = PlacementLevel::path_screen;
  if (!best) {  // (first > last: nothing better than the per-target count allowed)
    c.regions = 0;
    return;
  }
  const PathScreen& ps = best->second;
  c.regions = ps.full() ? best->first : 0;
  c.reachable_fraction = ps.reachable_fraction;
  c.min_j5_deg = ps.min_j5_deg;
  c.min_limit_margin_deg = ps.min_limit_margin_deg;
  c.jumps = ps.jumps;
  c.laser_on_jumps = ps.laser_on_jumps;
}

std::tuple<long long, long long, long long, long long> place_key(const Placement& p) {
  const auto r = [](double x) { return static_cast<long long>(std::llround(x * 1000)); };
  return {r(p.distance_mm), r(p.height_mm), r(std::fmod(p.psi_deg + 720, 360)), r(p.azimuth_deg)};
}

void check_params(const PlacementParams& p) {
  const auto range = [](const char* what, double lo, double hi, double step) {
    if (!std::isfinite(lo) || !std::isfinite(hi) || !std::isfinite(step) || step <= 0 || lo > hi)
      fail(fmt::format("placement: the {} range [{}, {}] step {} needs min <= max and a step > 0", what, lo, hi, step));
  };
  range("distance", p.distance_min_mm, p.distance_max_mm, p.distance_step_mm);
  range("height", p.height_min_mm, p.height_max_mm, p.height_step_mm);
  if (p.distance_min_mm <= 0) fail("placement: the distances must be > 0 mm");
  if (!(p.psi_step_deg > 0) || p.psi_step_deg > 360) fail("placement: psi_step_deg must be in (0, 360]");
  if (p.azimuths_deg.empty()) fail("placement: no azimuth to search");
  if (p.verify_top < 1 || p.refine_rounds < 0 || p.refine_seeds < 1) fail("placement: verify_top and refine_seeds must be >= 1");
}

std::vector<double> steps(double lo, double hi, double step) {
  std::vector<double> v;
  const auto n = static_cast<long long>(std::floor((hi - lo) / step + 1e-9));
  for (long long i = 0; i <= n; ++i) v.push_back(lo + static_cast<double>(i) * step);
  return v;
}

std::string fmt_num(double x) { return fmt::format("{}", std::abs(x) < 5e-13 ? 0.0 : x); }

}  // namespace

Eigen::Isometry3d placement_transform(const Placement& p) {
  Eigen::Isometry3d t = rot_z(p.azimuth_deg * kDeg);
  Eigen::Isometry3d tr = Eigen::Isometry3d::Identity();
  tr.translation() = Eigen::Vector3d(p.distance_mm, 0, p.height_mm);
  return t * tr * rot_z(p.psi_deg * kDeg);
}

PlacementScreen screen_placement(const std::vector<Target>& targets, const RobotSetup& setup,
                                 const Eigen::Isometry3d& part_to_robot) {
  const Screener sc = make_screener(setup);
  return screen_with(sc, subsample(targets, 0), setup.regions > 0 ? setup.regions : setup.max_regions, part_to_robot);
}

PlacementResult search_placement(const PlacementInputs& in, const RobotSetup& base, const PlacementParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  check_params(params);
  if (!in.plan || !in.part || !in.index || !in.slices) fail("placement: no plan to place");
  const std::vector<Target>& targets = in.plan->path.targets;
  if (targets.empty()) fail("placement: the plan has no targets");
  const Screener sc = make_screener(base);
  const RobotModel& model = robot_model(base.model);
  const std::vector<Target> screened = screened_targets(targets, params.sample_targets, in.plan_params.approach_mm);
  const std::vector<const Target*> sample = pointers(screened);
  const int max_regions = base.regions > 0 ? base.regions : base.max_regions;
  PlacementResult result;
  result.sampled_targets = subsample(targets, params.sample_targets).size();

  using Key = std::tuple<long long, long long, long long, long long>;
  std::map<Key, PlacementCandidate> seen;
  // Per-target screen of the placements not seen yet (in parallel; each independent).
  const auto evaluate = [&](const std::vector<Placement>& todo) {
    std::vector<Placement> fresh;
    std::set<Key> keys;
    for (Placement p : todo) {
      p.psi_deg = std::fmod(std::fmod(p.psi_deg, 360) + 360, 360);
      const Key k = place_key(p);
      if (seen.count(k) || !keys.insert(k).second) continue;
      fresh.push_back(p);
    }
    std::vector<PlacementCandidate> out(fresh.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, fresh.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        PlacementCandidate& c = out[i];
        c.placement = fresh[i];
        c.part_to_robot = placement_transform(fresh[i]);
        c.screen = screen_with(sc, sample, max_regions, c.part_to_robot);
        take_screen(c);
      }
    });
    for (PlacementCandidate& c : out) seen.emplace(place_key(c.placement), std::move(c));
    result.screened += fresh.size();
  };
  const auto ranked = [&] {
    std::vector<PlacementCandidate*> v;
    for (auto& [k, c] : seen) v.push_back(&c);
    std::sort(v.begin(), v.end(), [&](const auto* a, const auto* b) { return better(*a, *b, params.turntable, params.min_margin_deg); });
    return v;
  };
  // Path screen of the best per-target-screened placements, the best turn psi of each (distance,
  // height), at most `count`; counts above `cap` are not tried (they cannot beat the best).
  const auto path_screen_best = [&](std::size_t count, int cap) {
    std::vector<PlacementCandidate*> todo;
    std::set<std::pair<long long, long long>> cells;
    for (PlacementCandidate* c : ranked()) {
      if (todo.size() >= count) break;
      if (c->level != PlacementLevel::target_screen || c->screen.regions == 0) continue;
      const Key k = place_key(c->placement);
      if (!cells.insert({std::get<0>(k), std::get<1>(k)}).second) continue;
      todo.push_back(c);
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, todo.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i)
        take_path_screen(*todo[i], targets, base, model, base.regions > 0 ? base.regions : todo[i]->screen.regions,
                         base.regions > 0 ? base.regions : cap);
    });
    result.path_screened += todo.size();
  };

  // The grid, per-target screened, then the best path-screened.
  {
    std::vector<Placement> grid;
    const auto ds = steps(params.distance_min_mm, params.distance_max_mm, params.distance_step_mm);
    const auto zs = steps(params.height_min_mm, params.height_max_mm, params.height_step_mm);
    const auto ps = steps(0, 360 - 1e-9, params.psi_step_deg);
    const double total = double(ds.size()) * double(zs.size()) * double(ps.size()) * double(params.azimuths_deg.size());
    if (total > 20000)
      fail(fmt::format("placement: {:.0f} grid placements; at most 20000 (coarser steps or narrower ranges)", total));
    for (double a : params.azimuths_deg)
      for (double d : ds)
        for (double z : zs)
          for (double p : ps) grid.push_back({d, z, p, a});
    evaluate(grid);
    path_screen_best(static_cast<std::size_t>(params.path_screen_top), max_regions);
  }
  // Refinement around the best: steps halved each round, the new placements screened both ways.
  double sd = params.distance_step_mm, sz = params.height_step_mm, sp = params.psi_step_deg;
  for (int round = 0; round < params.refine_rounds; ++round) {
    sd /= 2, sz /= 2, sp /= 2;
    const auto best = ranked();
    std::vector<Placement> todo;
    for (std::size_t s = 0; s < best.size() && s < static_cast<std::size_t>(params.refine_seeds); ++s) {
      const Placement c = best[s]->placement;
      for (int i = -1; i <= 1; ++i)
        for (int j = -1; j <= 1; ++j)
          for (int k = -1; k <= 1; ++k) {
            const double d = c.distance_mm + i * sd, z = c.height_mm + j * sz;
            if (d < params.distance_min_mm || d > params.distance_max_mm || z < params.height_min_mm || z > params.height_max_mm)
              continue;
            todo.push_back({d, z, c.psi_deg + k * sp, c.azimuth_deg});
          }
    }
    evaluate(todo);
    const PlacementCandidate* top = ranked().front();
    path_screen_best(static_cast<std::size_t>(params.path_screen_top), top->full_reach() ? top->regions : max_regions);
  }

  // Verification of the best path-screened candidates with the real region planner.
  std::vector<PlacementCandidate> cands;
  for (const auto* c : ranked()) cands.push_back(*c);
  int verified = 0, verified_full = 0;
  for (std::size_t i = 0; i < cands.size() && verified < 2 * params.verify_top; ++i) {
    // At least verify_top, and on until one reaches everything with the margin (at most twice as many).
    if (verified >= params.verify_top && verified_full > 0) break;
    PlacementCandidate& c = cands[i];
    if (c.level != PlacementLevel::path_screen) break;  // (ranked: the path-screened come first)
    // Exactly what `plan` with this placement will do: plan_regions with the job's robot.regions.
    RobotSetup setup = base;
    setup.part_to_robot = c.part_to_robot;
    const std::optional<RegionsResult> best =
        plan_regions(in.plan->points, *in.part, *in.index, *in.slices, in.plan_params, setup);
    ++verified;
    const int screened_regions = c.regions;
    c.level = PlacementLevel::verified;
    c.reachable_fraction = best->reachable_fraction;
    c.laser_on_jumps = best->laser_on_jumps;
    c.regions = static_cast<int>(best->ranges.size());
    c.min_j5_deg = best->min_j5_deg;
    c.min_limit_margin_deg = best->min_limit_margin_deg;
    c.jumps = best->jumps;
    c.robot_cycle_s = best->plan.metrics.cycle_time_s;
    int changes = 0;
    double moves = 0;
    const auto& ts = best->plan.path.targets;
    for (std::size_t t = 1; t < ts.size(); ++t) {
      if (ts[t].region == ts[t - 1].region) continue;
      ++changes;
      moves += (best->tcp_in_base(t).translation() - best->tcp_in_base(t - 1).translation()).norm() / params.travel_speed_mm_s;
    }
    c.region_moves_s = moves;
    c.cycle_manual_s = c.robot_cycle_s + moves + changes * params.turn_time_s;
    c.cycle_turntable_s = c.robot_cycle_s + moves + changes * params.turntable_turn_s;
    if (c.full_reach()) {
      if (c.min_limit_margin_deg >= params.min_margin_deg) ++verified_full;
    } else {
      result.notes.push_back(fmt::format(
          "d {:.0f} mm, z0 {:.0f} mm, psi {:.1f} deg: {}; the region planner reaches {:.2f} % ({} laser-on jumps) with {} "
          "regions",
          c.placement.distance_mm, c.placement.height_mm, c.placement.psi_deg,
          screened_regions > 0 ? fmt::format("the path screen passed {} regions", screened_regions)
                               : std::string("the path screen passed no region count (the best left)"),
          100 * c.reachable_fraction, c.laser_on_jumps, c.regions));
      c.regions = c.full_reach() ? c.regions : 0;
    }
  }
  std::stable_sort(cands.begin(), cands.end(), [&](const auto& a, const auto& b) { return better(a, b, params.turntable, params.min_margin_deg); });
  constexpr std::size_t kKept = 20;
  if (cands.size() > kKept) cands.resize(kKept);
  result.candidates = std::move(cands);
  if (result.candidates.empty() || !result.candidates.front().full_reach() || !result.candidates.front().verified())
    result.notes.push_back("no placement searched reaches every target: widen the ranges, allow more regions "
                           "(robot.max_regions) or another tool (tool.mount_tilt_deg)");
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

std::optional<PlacementAdvice> advise_placement(const std::vector<Target>& targets, const RobotSetup& setup, double lift_mm) {
  if (targets.empty()) return std::nullopt;
  const Screener sc = make_screener(setup);
  const RobotModel& model = robot_model(setup.model);
  const std::vector<Target> screened = screened_targets(targets, 300, lift_mm);
  const std::vector<const Target*> sample = pointers(screened);
  const int max_regions = setup.regions > 0 ? setup.regions : setup.max_regions;
  const Eigen::Vector3d p = setup.part_to_robot.translation();
  Eigen::Vector3d u(p.x(), p.y(), 0);
  const double dist = u.norm();
  u = dist > 1e-9 ? Eigen::Vector3d(u / dist) : Eigen::Vector3d::UnitX();
  std::vector<PlacementCandidate> moves;
  for (int i = -6; i <= 6; ++i)
    for (int j = -4; j <= 4; ++j) {
      if (i == 0 && j == 0) continue;
      PlacementCandidate c;
      c.placement.distance_mm = 100.0 * i;  // (here: the move closer, and up)
      c.placement.height_mm = 100.0 * j;
      Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
      t.translation() = -c.placement.distance_mm * u + c.placement.height_mm * Eigen::Vector3d::UnitZ();
      c.part_to_robot = t * setup.part_to_robot;
      moves.push_back(c);
    }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, moves.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      moves[i].screen = screen_with(sc, sample, max_regions, moves[i].part_to_robot);
      take_screen(moves[i]);
    }
  });
  // The smallest move (L1, 100 mm steps) that passes both screens; the per-target screen first
  // (cheap), the path screen on at most kPathScreened of them, in the order of the move's size.
  const auto size = [](const PlacementCandidate& c) { return std::abs(c.placement.distance_mm) + std::abs(c.placement.height_mm); };
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < moves.size(); ++i)
    if (moves[i].screen.regions > 0) order.push_back(i);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto ka = std::make_tuple(size(moves[a]), -std::floor(std::min(margin_score(moves[a].min_j5_deg, moves[a].min_limit_margin_deg), kMarginCapDeg)), a);
    const auto kb = std::make_tuple(size(moves[b]), -std::floor(std::min(margin_score(moves[b].min_j5_deg, moves[b].min_limit_margin_deg), kMarginCapDeg)), b);
    return ka < kb;
  });
  constexpr std::size_t kPathScreened = 12;
  if (order.size() > kPathScreened) order.resize(kPathScreened);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, order.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i)
      take_path_screen(moves[order[i]], targets, setup, model, setup.regions > 0 ? setup.regions : moves[order[i]].screen.regions,
                       max_regions);
  });
  // The smallest that keeps the joints kAdviceMarginDeg from their limits (the region plan's own arcs
  // reach a little beyond the unsplit rings' region split), else the smallest.
  constexpr double kAdviceMarginDeg = 3;
  std::optional<std::size_t> best;
  const auto advice_key = [&](std::size_t i) {
    return std::make_tuple(moves[i].min_limit_margin_deg < kAdviceMarginDeg, size(moves[i]), moves[i].regions, i);
  };
  for (std::size_t i : order) {
    if (!moves[i].full_reach()) continue;
    if (!best || advice_key(i) < advice_key(*best)) best = i;
  }
  if (!best) return std::nullopt;
  const PlacementCandidate& m = moves[*best];
  PlacementAdvice a;
  a.closer_mm = m.placement.distance_mm;
  a.up_mm = m.placement.height_mm;
  a.part_to_robot = m.part_to_robot;
  a.distance_mm = Eigen::Vector3d(a.part_to_robot.translation().x(), a.part_to_robot.translation().y(), 0).norm();
  a.height_mm = a.part_to_robot.translation().z();
  a.regions = m.regions;
  std::string what;
  if (a.closer_mm != 0)
    what = fmt::format("{:.0f} mm {}", std::abs(a.closer_mm), a.closer_mm > 0 ? "closer to the robot" : "farther from the robot");
  if (a.up_mm != 0) what += fmt::format("{}{:.0f} mm {}", what.empty() ? "" : " and ", std::abs(a.up_mm), a.up_mm > 0 ? "up" : "down");
  a.text = fmt::format(
      "placement: moving the part {} (its base centre {:.2f} m from the robot's axis 1, base at z {:.0f} mm) reaches every "
      "target with {} region{} (screened; plan it to confirm); `cleanpath place` searches the whole cell",
      what, a.distance_mm / 1000, a.height_mm, a.regions, a.regions == 1 ? "" : "s");
  return a;
}

std::string placement_to_yaml(const PlacementCandidate& c, const PlacementParams& params, const std::string& robot_model) {
  std::string s;
  s += "# cleanpath place: a NOMINAL placement of the part in front of the robot, not a calibration.\n";
  s += "# plan with it: --set robot.placement=THIS_FILE (every program header and the report then say\n";
  s += "# NOT CALIBRATED); measure the real cell (cleanpath calibrate) before cleaning a part.\n";
  s += "# part_to_robot: the part frame (z = symmetry axis, origin = base centre) in the robot base frame,\n";
  s += "# 4x4 row major, mm; = Rz(azimuth) T(distance, 0, height) Rz(psi).\n";
  s += "part_to_robot:\n";
  const Eigen::Matrix4d m = c.part_to_robot.matrix();
  for (int r = 0; r < 4; ++r)
    s += fmt::format("  - [{}, {}, {}, {}]\n", fmt_num(m(r, 0)), fmt_num(m(r, 1)), fmt_num(m(r, 2)), fmt_num(m(r, 3)));
  s += fmt::format("robot: \"{}\"\n", robot_model);
  s += fmt::format("distance_mm: {}\n", fmt_num(c.placement.distance_mm));
  s += fmt::format("height_mm: {}\n", fmt_num(c.placement.height_mm));
  s += fmt::format("psi_deg: {}\n", fmt_num(c.placement.psi_deg));
  s += fmt::format("azimuth_deg: {}\n", fmt_num(c.placement.azimuth_deg));
  const bool v = c.verified();
  s += fmt::format("verified: {}  # by the region planner (plan_regions), not only the screens\n", v ? "true" : "false");
  s += fmt::format("regions: {}\n", c.regions);
  s += fmt::format("reachable_fraction: {:.6f}\n", c.reachable_fraction);
  s += fmt::format("min_j5_deg: {:.2f}\n", c.min_j5_deg);
  s += fmt::format("min_limit_margin_deg: {:.2f}\n", c.min_limit_margin_deg);
  s += fmt::format("laser_on_jumps: {}\n", c.laser_on_jumps);
  if (v) {
    s += fmt::format("robot_cycle_s: {:.1f}\n", c.robot_cycle_s);
    s += fmt::format("cycle_time_s: {:.1f}  # robot cycle + moves between regions + {} s per manual turn (robot.turn_time_s)\n",
                     c.cycle_manual_s, fmt_num(params.turn_time_s));
    s += fmt::format("cycle_time_turntable_s: {:.1f}  # the same with a turntable ({} s per turn)\n", c.cycle_turntable_s,
                     fmt_num(params.turntable_turn_s));
  }
  return s;
}

Eigen::Isometry3d read_placement_file(const std::filesystem::path& yaml) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(yaml, ec)) throw Error(yaml, "placement file not found");
  const MappedFile file(yaml);
  const std::string text(file.view());
  check_yaml_keys(text, yaml);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(yaml, "not valid YAML: " + e.msg, Location::line(static_cast<std::uint64_t>(e.mark.line + 1)));
  }
  if (!root.IsMap() || !root["part_to_robot"])
    throw Error(yaml, "no 'part_to_robot' matrix (4 rows of 4 numbers; see cleanpath place)");
  const YAML::Node m = root["part_to_robot"];
  const auto mark = [&](const YAML::Node& n) { return Location::line(static_cast<std::uint64_t>(n.Mark().line + 1)); };
  std::vector<double> v;
  const auto number = [&](const YAML::Node& n) {
    if (!n.IsScalar()) throw Error(yaml, "part_to_robot: expected a number", mark(n));
    double x = 0;
    try {
      x = n.as<double>();
    } catch (const YAML::Exception&) {
      throw Error(yaml, fmt::format("part_to_robot: '{}' is not a number", n.Scalar()), mark(n));
    }
    if (!std::isfinite(x) || std::abs(x) > 1e5)
      throw Error(yaml, fmt::format("part_to_robot: {} is not a finite number within +-100000 mm", n.Scalar()), mark(n));
    v.push_back(x);
  };
  if (!m.IsSequence() || m.size() != 4) throw Error(yaml, "part_to_robot: expected 4 rows of 4 numbers", mark(m));
  for (const auto& row : m) {
    if (!row.IsSequence() || row.size() != 4) throw Error(yaml, "part_to_robot: each row must be a list of 4 numbers", mark(row));
    for (const auto& x : row) number(x);
  }
  return parse_matrix4(v, yaml.string());
}

}  // namespace cleanpath
