// Path reachability: one arm configuration, per-target roll and joint turn by dynamic programming.
// See robot/reachability.hpp.
#include "cleanpath/robot/reachability.hpp"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
constexpr double kRollWeight = 1e-6;  // tie-break only: prefer the planned tool orientation
constexpr int kConfigs = 8;

struct State {
  Joints q;
  int roll = 0;     // index into the roll samples
  double cost = 0;  // per-state cost (soft limit margin, roll tie-break), already averaged
};
using Layers = std::array<std::vector<State>, kConfigs>;

// DP value: fewest laser-on jumps first, then fewest jumps, then least cost (the header).
struct Value {
  int laser_on_jumps = std::numeric_limits<int>::max();
  int jumps = std::numeric_limits<int>::max();
  double cost = std::numeric_limits<double>::infinity();
  bool operator<(const Value& o) const {
    if (laser_on_jumps != o.laser_on_jumps) return laser_on_jumps < o.laser_on_jumps;
    return jumps != o.jumps ? jumps < o.jumps : cost < o.cost;
  }
};

struct Back {
  std::int32_t prev = -1;  // state of the previous reachable target, -1 at the start
  bool jump = false;       // that move exceeds the step limit
};

// Everything needed to build the states of one target, identically every time it is asked.
struct StateBuilder {
  const RobotModel& robot;
  const Eigen::Isometry3d tcp_to_flange;
  const std::vector<double>& rolls;
  double min_j5, soft, per_target;

  Eigen::Isometry3d flange(const Eigen::Isometry3d& tcp, double roll) const {
    return tcp * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) * tcp_to_flange;
  }

  Layers build(const Eigen::Isometry3d& tcp) const {
    Layers layers;
    for (std::size_t k = 0; k < rolls.size(); ++k) {
      const auto branches = inverse_branches(robot, flange(tcp, rolls[k]));
      for (int c = 0; c < kConfigs; ++c) {
        const auto& b = branches[static_cast<std::size_t>(c)];
        if (!b || std::abs((*b)[4]) < min_j5) continue;
        bool arm_ok = true;
        for (int j : {0, 1, 2, 4}) arm_ok = arm_ok && (*b)[j] >= robot.lower[j] && (*b)[j] <= robot.upper[j];
        if (!arm_ok) continue;
        // Each turn of J4 and J6 inside the limits is its own state.
        double j4[5], j6[5];
        int n4 = 0, n6 = 0;
        for (int t = -2; t <= 2; ++t) {
          const double a4 = (*b)[3] + 2 * kPi * t, a6 = (*b)[5] + 2 * kPi * t;
          if (a4 >= robot.lower[3] && a4 <= robot.upper[3]) j4[n4++] = a4;
          if (a6 >= robot.lower[5] && a6 <= robot.upper[5]) j6[n6++] = a6;
        }
        for (int u4 = 0; u4 < n4; ++u4) {
          for (int u6 = 0; u6 < n6; ++u6) {
            Joints q = *b;
            q[3] = j4[u4];
            q[5] = j6[u6];
            double cost = kRollWeight * rolls[k] * rolls[k];
            if (soft > 0) {
              for (int j = 0; j < 6; ++j) {
                const double m = std::min(q[j] - robot.lower[j], robot.upper[j] - q[j]);
                if (m < soft) cost += soft - m;
              }
            }
            layers[static_cast<std::size_t>(c)].push_back({q, static_cast<int>(k), cost * per_target});
          }
        }
      }
    }
    // Sorted by J6 (the predecessor search relies on it), ties by roll and J4: a fixed order.
    for (auto& layer : layers) {
      std::sort(layer.begin(), layer.end(), [](const State& a, const State& b) {
        if (a.q[5] != b.q[5]) return a.q[5] < b.q[5];
        if (a.roll != b.roll) return a.roll < b.roll;
        return a.q[3] < b.q[3];
      });
    }
    return layers;
  }
};

// The dynamic programme of one configuration, fed one target at a time. Only the last reachable
// layer's states and values are kept, plus a back pointer per state of every target.
class ConfigDp {
 public:
  ConfigDp(std::size_t n, double max_step) : back_(n), max_step_(max_step) {}

  /// laser: the move ending at target i is laser-on. A move into a reachable target bridges the
  /// unreachable ones before it: it is laser-on when any of the moves it replaces is.
  void add(std::size_t i, std::vector<State>&& cur, bool laser) {
    laser_pending_ = laser_pending_ || laser;
    if (cur.empty()) return;
    const bool on = laser_pending_;
    laser_pending_ = false;
    ++reachable_;
    std::vector<Value> value(cur.size());
    auto& back = back_[i];
    back.assign(cur.size(), Back{});
    if (prev_states_.empty()) {
      for (std::size_t s = 0; s < cur.size(); ++s) value[s] = {0, 0, cur[s].cost};
    } else {
      const auto& pl = prev_states_;
      const auto& pv = prev_values_;
      // Best predecessor for a jump (any state): by the same order as every value.
      std::size_t best_prev = 0;
      for (std::size_t p = 1; p < pl.size(); ++p)
        if (pv[p] < pv[best_prev]) best_prev = p;
      for (std::size_t s = 0; s < cur.size(); ++s) {
        const Joints& q = cur[s].q;
        Value best;
        std::int32_t arg = -1;
        // Layers are sorted by J6: only predecessors within one step of this J6 can qualify.
        const auto lo = std::lower_bound(pl.begin(), pl.end(), q[5] - max_step_,
                                         [](const State& st, double v) { return st.q[5] < v; });
        for (auto it = lo; it != pl.end() && it->q[5] <= q[5] + max_step_; ++it) {
          const std::size_t p = static_cast<std::size_t>(it - pl.begin());
          double c = 0;
          bool ok = true;
          for (int j = 0; j < 6; ++j) {
            const double d = std::abs(q[j] - it->q[j]);
            if (d > max_step_) {
              ok = false;
              break;
            }
            c += d + d * d;  // total travel, plus a preference for even steps
          }
          if (!ok) continue;
          const Value v{pv[p].laser_on_jumps, pv[p].jumps, pv[p].cost + c + cur[s].cost};
          if (v < best) {
            best = v;
            arg = static_cast<std::int32_t>(p);
          }
        }
        const Value vj{pv[best_prev].laser_on_jumps + (on ? 1 : 0), pv[best_prev].jumps + 1,
                       pv[best_prev].cost + cur[s].cost};
        if (arg < 0 || vj < best) {
          best = vj;
          arg = static_cast<std::int32_t>(best_prev);
          back[s].jump = true;
        }
        value[s] = best;
        back[s].prev = arg;
      }
    }
    prev_states_ = std::move(cur);
    prev_values_ = std::move(value);
    last_ = static_cast<std::int64_t>(i);
  }

  int reachable() const { return reachable_; }
  /// The best end value (meaningful when reachable() > 0).
  Value best() const {
    Value b;
    for (const auto& v : prev_values_)
      if (v < b) b = v;
    return b;
  }
  /// Per target: the chosen state index (-1 unreachable) and whether a jump precedes it.
  void backtrack(std::vector<std::int32_t>& chosen, std::vector<bool>& jump) const {
    const std::size_t n = back_.size();
    chosen.assign(n, -1);
    jump.assign(n, false);
    if (last_ < 0) return;
    std::int32_t s = 0;
    for (std::size_t k = 1; k < prev_values_.size(); ++k)
      if (prev_values_[k] < prev_values_[static_cast<std::size_t>(s)]) s = static_cast<std::int32_t>(k);
    for (std::int64_t i = last_; i >= 0 && s >= 0; --i) {
      const auto& b = back_[static_cast<std::size_t>(i)];
      if (b.empty()) continue;
      chosen[static_cast<std::size_t>(i)] = s;
      jump[static_cast<std::size_t>(i)] = b[static_cast<std::size_t>(s)].jump;
      s = b[static_cast<std::size_t>(s)].prev;
    }
  }

 private:
  std::vector<std::vector<Back>> back_;
  std::vector<State> prev_states_;
  std::vector<Value> prev_values_;
  std::int64_t last_ = -1;
  int reachable_ = 0;
  bool laser_pending_ = false;  // a laser-on move since the last reachable target
  double max_step_;
};

constexpr std::size_t kBlock = 256;  // targets whose states are built together (bounds memory)

}  // namespace

std::vector<double> roll_samples(const ReachParams& params) {
  std::vector<double> out;
  if (params.roll_step_deg <= 0 || params.roll_range_deg <= 0) return {0.0};
  const double range = std::min(params.roll_range_deg, 180.0);
  const int n = static_cast<int>(std::floor(range / params.roll_step_deg + 1e-9));
  for (int k = -n; k <= n; ++k) {
    const double deg = k * params.roll_step_deg;
    if (deg >= 180.0 - 1e-9) continue;  // +180 is -180
    out.push_back(deg * kDeg);
  }
  return out;
}

ReachResult solve_path(const RobotModel& robot, const Eigen::Isometry3d& flange_to_tcp,
                       const std::vector<Eigen::Isometry3d>& tcp_in_base, const ReachParams& params,
                       const std::vector<bool>& laser_on) {
  if (!(params.max_joint_step_deg > 0)) fail(fmt::format("robot.max_joint_step_deg must be > 0, got {}", params.max_joint_step_deg));
  if (!(params.roll_range_deg >= 0) || !std::isfinite(params.roll_step_deg))
    fail(fmt::format("roll range must be >= 0 and the step finite, got range {} step {}", params.roll_range_deg, params.roll_step_deg));
  if (params.roll_step_deg > 0 && std::min(params.roll_range_deg, 180.0) / params.roll_step_deg > 1800)
    fail(fmt::format("roll_step_deg {} is too fine for a roll range of {} deg (more than 3600 samples)",
                     params.roll_step_deg, params.roll_range_deg));
  if (!(params.min_j5_deg >= 0) || !(params.soft_margin_deg >= 0))
    fail(fmt::format("min_j5_deg and soft_margin_deg must be >= 0, got {} and {}", params.min_j5_deg, params.soft_margin_deg));

  if (!laser_on.empty() && laser_on.size() != tcp_in_base.size())
    fail(fmt::format("{} laser flags for {} targets", laser_on.size(), tcp_in_base.size()));

  const std::size_t n = tcp_in_base.size();
  // The move ending at target i is laser-on (every move without flags: the safe assumption).
  const auto laser = [&](std::size_t i) { return laser_on.empty() || laser_on[i]; };
  const std::vector<double> rolls = roll_samples(params);
  // Per-target costs are averaged over the path, so their weight against the joint travel does
  // not depend on how finely the path is sampled.
  const StateBuilder builder{robot, flange_to_tcp.inverse(), rolls, params.min_j5_deg * kDeg,
                             params.soft_margin_deg * kDeg, n > 0 ? 1.0 / static_cast<double>(n) : 0.0};
  const double max_step = params.max_joint_step_deg * kDeg;

  // Blocks of targets: their states are built in parallel (each target in its own slot), then each
  // configuration's programme consumes them in target order (configurations in parallel).
  std::vector<ConfigDp> dps;
  for (int c = 0; c < kConfigs; ++c) dps.emplace_back(n, max_step);
  std::vector<Layers> block;
  for (std::size_t b0 = 0; b0 < n; b0 += kBlock) {
    const std::size_t b1 = std::min(n, b0 + kBlock);
    block.assign(b1 - b0, Layers{});
    tbb::parallel_for(tbb::blocked_range<std::size_t>(b0, b1, 8), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) block[i - b0] = builder.build(tcp_in_base[i]);
    });
    tbb::parallel_for(0, kConfigs, [&](int c) {
      for (std::size_t i = b0; i < b1; ++i)
        dps[static_cast<std::size_t>(c)].add(i, std::move(block[i - b0][static_cast<std::size_t>(c)]), laser(i));
    });
  }

  int best = -1;
  for (int c = 0; c < kConfigs; ++c) {
    const auto& d = dps[static_cast<std::size_t>(c)];
    if (d.reachable() == 0) continue;
    if (best < 0) {
      best = c;
      continue;
    }
    const auto& b = dps[static_cast<std::size_t>(best)];
    if (d.reachable() > b.reachable() || (d.reachable() == b.reachable() && d.best() < b.best())) best = c;
  }

  ReachResult out;
  out.targets.resize(n);
  out.configuration = best;
  if (n == 0) {
    out.note = "no targets";
    return out;
  }
  if (best < 0) {
    out.note = fmt::format("none of the {} targets is reachable by {} (in the joint limits, |J5| >= {} deg)", n,
                           robot.name, params.min_j5_deg);
    return out;
  }
  std::vector<std::int32_t> chosen;
  std::vector<bool> jump;
  dps[static_cast<std::size_t>(best)].backtrack(chosen, jump);
  // The chosen states, rebuilt (the same construction gives the same ordered states).
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      if (chosen[i] < 0) continue;
      const Layers layers = builder.build(tcp_in_base[i]);
      const State& s = layers[static_cast<std::size_t>(best)][static_cast<std::size_t>(chosen[i])];
      TargetReach& t = out.targets[i];
      t.reachable = true;
      t.joints = s.q;
      t.roll_rad = rolls[static_cast<std::size_t>(s.roll)];
      t.j5_deg = std::abs(s.q[4]) / kDeg;
      t.limit_margin_deg = limit_margin(robot, s.q) / kDeg;
      t.jump_before = jump[i];
      t.flange = builder.flange(tcp_in_base[i], t.roll_rad);
    }
  });
  out.min_j5_deg = std::numeric_limits<double>::infinity();
  out.min_limit_margin_deg = std::numeric_limits<double>::infinity();
  const TargetReach* prev = nullptr;
  int reachable = 0, largest_joint = -1;
  bool largest_on = false, pending = false;
  for (std::size_t i = 0; i < n; ++i) {
    TargetReach& t = out.targets[i];
    pending = pending || laser(i);  // as the programme saw it (ConfigDp::add)
    if (!t.reachable) continue;
    ++reachable;
    t.laser_on = pending;
    pending = false;
    out.min_j5_deg = std::min(out.min_j5_deg, t.j5_deg);
    out.min_limit_margin_deg = std::min(out.min_limit_margin_deg, t.limit_margin_deg);
    if (t.jump_before) {
      ++out.jumps;
      if (t.laser_on) ++out.laser_on_jumps;
    }
    // Every move counts, jumps included: the largest step is what the robot really does.
    if (prev) {
      for (int j = 0; j < 6; ++j) {
        const double d = std::abs(t.joints[j] - prev->joints[j]) / kDeg;
        if (d > t.step_deg) t.step_deg = d, t.step_joint = j;
      }
      double& m = t.laser_on ? out.max_step_laser_on_deg : out.max_step_laser_off_deg;
      m = std::max(m, t.step_deg);
      if (t.step_deg > out.max_step_deg) out.max_step_deg = t.step_deg, largest_joint = t.step_joint, largest_on = t.laser_on;
    }
    prev = &t;
  }
  out.reachable_fraction = static_cast<double>(reachable) / static_cast<double>(n);
  std::string jumps = fmt::format("{} joint jump{} above {} deg", out.jumps, out.jumps == 1 ? "" : "s",
                                  params.max_joint_step_deg);
  if (out.jumps > 0)
    jumps += out.laser_on_jumps == 0 ? " (all on laser-off moves: reorientations with the laser off)"
                                     : fmt::format(" ({} on laser-on moves)", out.laser_on_jumps);
  std::string largest = fmt::format("largest joint step {:.2f} deg", out.max_step_deg);
  if (largest_joint >= 0)
    largest += fmt::format(" (J{}, laser-{} move; laser-on moves {:.2f} deg, laser-off moves {:.2f} deg)",
                           largest_joint + 1, largest_on ? "on" : "off", out.max_step_laser_on_deg,
                           out.max_step_laser_off_deg);
  out.note = fmt::format("{}: {} of {} targets reachable in configuration cfx {}, {}, min |J5| {:.1f} deg, "
                         "min limit margin {:.1f} deg, {}",
                         robot.name, reachable, n, best, jumps, out.min_j5_deg, out.min_limit_margin_deg, largest);
  return out;
}

}  // namespace cleanpath
