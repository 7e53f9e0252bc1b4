#include "cleanpath/robot/regions.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <tuple>
#include <numbers>

#include "cleanpath/core/error.hpp"
#include "cleanpath/plan/head_clearance.hpp"
#include "robot/pose.hpp"

namespace cleanpath {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;
constexpr double kDeg = std::numbers::pi / 180;

using robot_detail::pose_of;
using robot_detail::rot_z;

/// The azimuth (part frame) that faces the robot: towards the robot base from the part axis.
double facing_azimuth(const RobotSetup& setup) {
  const Eigen::Vector3d base_in_part = setup.part_to_robot.inverse() * Eigen::Vector3d::Zero();
  return std::atan2(base_in_part.y(), base_in_part.x());
}

/// `a` + 2 pi k inside the table's limits, the nearest to 0; throws when none is.
double fit_table_limits(double a, const TurntableSetup& t) {
  const double lo = t.min_deg * kDeg, hi = t.max_deg * kDeg;
  double best = 0;
  bool found = false;
  for (int k = -8; k <= 8; ++k) {
    const double v = a + k * kTwoPi;
    if (v < lo - 1e-9 || v > hi + 1e-9) continue;
    if (!found || std::abs(v) < std::abs(best)) best = v, found = true;
  }
  if (!found)
    fail(fmt::format("turntable: the region angle {:.2f} deg is outside turntable.limits_deg [{}, {}] (every "
                     "turn of a full revolution must fit)", a / kDeg, t.min_deg, t.max_deg));
  return best;
}

/// Coordinated turntable (TurntableSetup): the table angle at each target, so the target's azimuth
/// faces the robot; unwrapped along the path, the change over each move capped at the table's speed
/// times the move's duration (its length at its speed, plus the dwell before it), then the whole
/// path shifted by whole turns into the limits.
std::vector<double> coordinated_angles(const Path& path, const RobotSetup& setup) {
  const auto& ts = path.targets;
  std::vector<double> a(ts.size(), 0.0);
  if (ts.empty()) return a;
  const double facing = facing_azimuth(setup);
  const double rate = setup.turntable.speed_deg_s * kDeg;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const Eigen::Vector3d& f = ts[i].focus;
    const double ideal = facing - std::atan2(f.y(), f.x());
    if (i == 0) {
      a[i] = std::remainder(ideal, kTwoPi);
      continue;
    }
    const double want = a[i - 1] + std::remainder(ideal - a[i - 1], kTwoPi);
    const double v = ts[i].speed_mm_s > 0 ? ts[i].speed_mm_s : 100.0;
    const double dt = (f - ts[i - 1].focus).norm() / v + ts[i - 1].dwell_s;
    const double cap = rate * dt;
    a[i] = a[i - 1] + std::clamp(want - a[i - 1], -cap, cap);
  }
  const auto [mn, mx] = std::minmax_element(a.begin(), a.end());
  const double lo = setup.turntable.min_deg * kDeg, hi = setup.turntable.max_deg * kDeg;
  if (*mx - *mn > hi - lo + 1e-9)
    fail(fmt::format("turntable: the coordinated path turns the table over {:.0f} deg, more than turntable.limits_deg "
                     "[{}, {}] allow (plan.pattern serpentine keeps it within about one turn)",
                     (*mx - *mn) / kDeg, setup.turntable.min_deg, setup.turntable.max_deg));
  // A shift s of the whole path into the limits: s in [lo - min, hi - max]. Whole turns keep each
  // target facing the robot; when no whole turn fits, the end of that interval nearest one, i.e.
  // the arm works the rings that much off its facing side (noted).
  const double s_lo = lo - *mn, s_hi = hi - *mx;
  double s = std::round((s_lo + s_hi) / 2 / kTwoPi) * kTwoPi;
  if (s < s_lo - 1e-9 || s > s_hi + 1e-9) {
    const double k_lo = std::floor(s_lo / kTwoPi) * kTwoPi, k_hi = std::ceil(s_hi / kTwoPi) * kTwoPi;
    s = (s_lo - k_lo) < (k_hi - s_hi) ? s_lo : s_hi;
  }
  for (double& v : a) v += s;
  return a;
}

/// The reachability of every target of r.plan, region by region, and its statistics (r's reach,
/// jumps, steps, margins, per-region notes); returns the number of reachable targets.
std::size_t solve_reach(RegionsResult& r, const RobotSetup& setup, const RobotModel& model) {
  r.base_to_table = setup.table_frame();
  r.table_rad.clear();
  if (setup.turntable.enabled && setup.turntable.coordinated) r.table_rad = coordinated_angles(r.plan.path, setup);
  std::size_t reachable = 0;
  r.jumps = r.laser_on_jumps = 0;
  r.max_step_deg = r.max_step_laser_on_deg = r.max_step_laser_off_deg = 0;
  const auto& ts = r.plan.path.targets;
  r.reach.assign(ts.size(), {});
  r.min_j5_deg = 1e300;
  r.min_limit_margin_deg = 1e300;
  for (std::size_t reg = 0; reg < r.ranges.size(); ++reg) {
    std::vector<std::size_t> idx;
    std::vector<Eigen::Isometry3d> poses;
    std::vector<bool> laser;  // the move ending at the target is laser-on: no jump there (issue 14)
    for (std::size_t i = 0; i < ts.size(); ++i)
      if (ts[i].region == static_cast<int>(reg))
        idx.push_back(i), poses.push_back(r.tcp_in_base(i)), laser.push_back(ts[i].laser);
    if (idx.empty()) continue;
    const ReachResult rr = solve_path(model, setup.flange_to_tcp, poses, setup.reach, laser);
    for (std::size_t k = 0; k < idx.size(); ++k) {
      r.reach[idx[k]] = rr.targets[k];
      if (rr.targets[k].reachable) ++reachable;
    }
    r.jumps += rr.jumps;
    r.laser_on_jumps += rr.laser_on_jumps;
    r.max_step_deg = std::max(r.max_step_deg, rr.max_step_deg);
    r.max_step_laser_on_deg = std::max(r.max_step_laser_on_deg, rr.max_step_laser_on_deg);
    r.max_step_laser_off_deg = std::max(r.max_step_laser_off_deg, rr.max_step_laser_off_deg);
    if (rr.configuration >= 0) {
      r.min_j5_deg = std::min(r.min_j5_deg, rr.min_j5_deg);
      r.min_limit_margin_deg = std::min(r.min_limit_margin_deg, rr.min_limit_margin_deg);
    }
    if (!rr.note.empty()) r.notes.push_back(fmt::format("region {}: {}", reg + 1, rr.note));
  }
  if (r.min_j5_deg > 1e299) r.min_j5_deg = 0;
  if (r.min_limit_margin_deg > 1e299) r.min_limit_margin_deg = 0;
  r.reachable_fraction = ts.empty() ? 0.0 : double(reachable) / double(ts.size());
  return reachable;
}

struct Attempt {
  RegionsResult r;
  std::size_t reachable = 0;
};

Attempt attempt(int n, double facing, const std::vector<CleaningPoint>& points, const PointCloud& cloud,
                const NeighbourIndex& index, const Slices& slices, const PlanParams& pp, const RobotSetup& setup,
                const RobotModel& model) {
  Attempt a;
  RegionsResult& r = a.r;
  r.part_to_robot = setup.part_to_robot;
  if (n == 1) {
    r.ranges.push_back({0.0, kTwoPi});
    r.turn_rad.push_back(0.0);
  } else {
    const double w = kTwoPi / n;
    for (int k = 0; k < n; ++k) {
      double b = std::fmod(facing - w / 2 + k * w, kTwoPi);
      if (b < 0) b += kTwoPi;
      r.ranges.push_back({b, b + w});
      const double turn = std::remainder(-k * w, kTwoPi);
      r.turn_rad.push_back(setup.turntable.enabled ? fit_table_limits(turn, setup.turntable) : turn);
    }
  }
  r.plan = plan_from_points(points, cloud, index, slices, pp, r.ranges);
  a.reachable = solve_reach(r, setup, model);
  return a;
}

/// The notes on a solved plan: unreachable targets, joint jumps, the regions.
void summary_notes(RegionsResult& r, std::size_t reachable, const RobotSetup& setup, const RobotModel& model) {
  const bool coordinated = setup.turntable.enabled && setup.turntable.coordinated;
  const int hi = coordinated ? 1 : setup.regions > 0 ? setup.regions : setup.max_regions;
  if (r.reachable_fraction < 1.0)
    r.notes.push_back(fmt::format("{} of {} targets are not reachable by the {} with up to {} regions",
                                  r.plan.path.targets.size() - reachable, r.plan.path.targets.size(), model.name,
                                  hi));
  if (r.laser_on_jumps > 0)
    r.notes.push_back(fmt::format("{} joint jump{} above {} deg on laser-on moves (best of up to {} regions, {} kept): "
                                  "the safety gate refuses them",
                                  r.laser_on_jumps, r.laser_on_jumps == 1 ? "" : "s", setup.reach.max_joint_step_deg, hi,
                                  r.ranges.size()));
  else if (r.jumps > 0)
    r.notes.push_back(fmt::format("{} joint jump{} above {} deg, all on laser-off moves: the robot reorients the "
                                  "tool there with the laser off",
                                  r.jumps, r.jumps == 1 ? "" : "s", setup.reach.max_joint_step_deg));
  if (coordinated && !r.table_rad.empty()) {
    const auto [mn, mx] = std::minmax_element(r.table_rad.begin(), r.table_rad.end());
    const Eigen::Vector3d& f0 = r.plan.path.targets.front().focus;
    const double off = std::remainder(r.table_rad.front() - (facing_azimuth(setup) - std::atan2(f0.y(), f0.x())), kTwoPi);
    r.notes.push_back(fmt::format("coordinated turntable {}: the table turns with each ring ({:.0f}..{:.0f} deg), one region{}",
                                  setup.turntable.unit, *mn / kDeg, *mx / kDeg,
                                  std::abs(off) > 1e-6 ? fmt::format("; the arm works {:.0f} deg off the side facing it (the "
                                                                     "table's limits)", off / kDeg)
                                                       : std::string()));
  } else if (r.ranges.size() > 1) {
    r.notes.push_back(fmt::format("{} regions of {:.1f} deg: {} between them", r.ranges.size(),
                                  360.0 / static_cast<double>(r.ranges.size()),
                                  setup.turntable.enabled ? "the turntable " + setup.turntable.unit + " turns the part"
                                                          : std::string("the operator turns the part")));
  }
}

/// robot.home_deg must be inside the joint limits.
void check_home(const RobotSetup& setup, const RobotModel& model) {
  const Joints home = joints_from_deg(setup.home_deg);
  if (!within_limits(model, home))
    fail(fmt::format("robot.home_deg [{}] is outside the joint limits of the {}", fmt::join(setup.home_deg, ", "),
                     model.name));
}

/// The regions holding targets, in program order, with their first and last target and the first
/// and last REACHABLE one (the joints the cell's moves start and end at; the first and last when
/// none is reachable: the gate refuses that program anyway).
struct Span {
  std::size_t region, first, last;
  std::size_t first_ok = 0, last_ok = 0;
};
std::vector<Span> region_spans(const RegionsResult& r) {
  std::vector<Span> out;
  const auto& ts = r.plan.path.targets;
  for (std::size_t reg = 0; reg < r.ranges.size(); ++reg) {
    Span s{reg, ts.size(), 0};
    bool ok = false;
    for (std::size_t i = 0; i < ts.size(); ++i) {
      if (ts[i].region != static_cast<int>(reg)) continue;
      s.first = std::min(s.first, i), s.last = i;
      if (i < r.reach.size() && r.reach[i].reachable) {
        if (!ok) s.first_ok = i;
        s.last_ok = i, ok = true;
      }
    }
    if (!ok) s.first_ok = s.first, s.last_ok = s.last;
    if (s.first < ts.size()) out.push_back(s);
  }
  return out;
}

/// Whether the routine of span k starts from home: the first, before a manual turn, and where the
/// arm configuration changes from the previous routine's end (see build_program).
bool starts_from_home(const RegionsResult& r, const std::vector<Span>& spans, std::size_t k, bool turntable,
                      const RobotModel& model) {
  if (k == 0) return true;
  const Span& a = spans[k - 1];
  const Span& b = spans[k];
  const bool turned = std::abs(std::remainder(r.turn_rad[b.region] - r.turn_rad[a.region], kTwoPi)) > 1e-9;
  if (!turntable && turned) return true;
  return arm_configuration(model, r.reach[a.last_ok].joints) != arm_configuration(model, r.reach[b.first_ok].joints);
}

}  // namespace

Eigen::Quaterniond commanded_orientation(const Eigen::Isometry3d& tcp, const TargetReach& reach) {
  Eigen::Quaterniond q(tcp.linear());
  if (reach.reachable && reach.roll_rad != 0) q = q * Eigen::AngleAxisd(reach.roll_rad, Eigen::Vector3d::UnitZ());
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;
  return q;
}

Eigen::Isometry3d RobotSetup::table_frame() const {
  return turntable.enabled && turntable.base_to_table ? *turntable.base_to_table : part_to_robot;
}

double RegionsResult::table_angle(std::size_t i) const {
  if (!table_rad.empty()) return table_rad[i];
  return turn_rad[static_cast<std::size_t>(plan.path.targets[i].region)];
}

Eigen::Isometry3d RegionsResult::table_motion(double angle) const {
  return base_to_table * rot_z(angle) * base_to_table.inverse();
}

Eigen::Isometry3d RegionsResult::tcp_in_base(std::size_t i) const {
  return table_motion(table_angle(i)) * part_to_robot * pose_of(plan.path.targets[i]);
}

RegionsResult plan_regions(const std::vector<CleaningPoint>& points, const PointCloud& cloud, const NeighbourIndex& index,
                           const Slices& slices, const PlanParams& pp, const RobotSetup& setup) {
  const RobotModel& model = robot_model(setup.model);
  if (setup.regions < 0 || setup.max_regions < 1) fail("robot.regions must be >= 0 and robot.max_regions >= 1");
  if (setup.turntable.enabled && !(setup.turntable.min_deg < setup.turntable.max_deg))
    fail("turntable.limits_deg must be [min, max] with min < max");
  check_home(setup, model);
  const double facing = facing_azimuth(setup);
  Attempt best;
  bool have = false;
  // A coordinated table turns the part under the arm during each ring: one region, full rings.
  const bool coordinated = setup.turntable.enabled && setup.turntable.coordinated;
  const int lo = coordinated ? 1 : setup.regions > 0 ? setup.regions : 1;
  const int hi = coordinated ? 1 : setup.regions > 0 ? setup.regions : setup.max_regions;
  // The region counts are tried in order until one reaches everything with no jump. The attempts
  // are independent: they run a batch at a time (as many as there are threads) and are judged in
  // order, so the choice is the sequential one whatever the thread count (at most a batch's worth
  // of attempts past the chosen one is discarded).
  const int batch = std::max(1, tbb::this_task_arena::max_concurrency());
  bool done = false;
  for (int n0 = lo; n0 <= hi && !done; n0 += batch) {
    const int n1 = std::min(hi, n0 + batch - 1);
    std::vector<Attempt> tried(static_cast<std::size_t>(n1 - n0 + 1));
    tbb::parallel_for(n0, n1 + 1, [&](int n) {
      tried[static_cast<std::size_t>(n - n0)] = attempt(n, facing, points, cloud, index, slices, pp, setup, model);
    });
    for (Attempt& a : tried) {
      const bool all = a.reachable == a.r.plan.path.targets.size() && a.r.jumps == 0;
      // Otherwise the best: most targets reachable, then fewest laser-on jumps (the gate refuses
      // them), then fewest jumps; the smallest count among equals.
      const auto rank = [](const Attempt& x) {
        return std::make_tuple(-static_cast<std::ptrdiff_t>(x.reachable), x.r.laser_on_jumps, x.r.jumps);
      };
      if (!have || rank(a) < rank(best)) best = std::move(a), have = true;
      if (all) {
        done = true;
        break;
      }
    }
  }
  RegionsResult r = std::move(best.r);
  summary_notes(r, best.reachable, setup, model);
  return r;
}

void resolve_reach(RegionsResult& r, const RobotSetup& setup) {
  const RobotModel& model = robot_model(setup.model);
  r.notes.clear();
  const std::size_t reachable = solve_reach(r, setup, model);
  summary_notes(r, reachable, setup, model);
}

Program build_program(const RegionsResult& r, const RobotSetup& setup, const ToolData& tool, double travel_speed_mm_s,
                      const std::vector<std::string>& header) {
  const RobotModel& model = robot_model(setup.model);
  Program p;
  p.name = "cleanpath";
  p.robot_model = model.name;
  p.tool = tool;
  p.base_to_wobj = r.part_to_robot;
  p.travel_speed_mm_s = travel_speed_mm_s;
  p.header = header;
  p.home_deg = setup.home_deg;
  p.turntable.present = setup.turntable.enabled;
  p.turntable.coordinated = setup.turntable.enabled && setup.turntable.coordinated;
  p.turntable.unit = setup.turntable.unit;
  p.turntable.base_to_table = r.base_to_table;
  const auto& ts = r.plan.path.targets;
  const Eigen::Isometry3d wobj_inv = r.part_to_robot.inverse();
  const std::vector<Span> spans = region_spans(r);
  for (std::size_t k = 0; k < spans.size(); ++k) {
    const std::size_t reg = spans[k].region;
    Routine rt;
    rt.name = fmt::format("region_{}", reg + 1);
    rt.turn_deg = r.turn_rad[reg] / kDeg;  // absolute: from the part's position at calibration
    // Home first; then before the operator turns the part (the arm leaves it), and where the arm
    // configuration changes (a joint move from the last region could swing the arm through its
    // singularities next to the part).
    rt.home_before = starts_from_home(r, spans, k, p.turntable.present, model);
    for (std::size_t i = spans[k].first; i <= spans[k].last; ++i) {
      const Target& t = ts[i];
      if (t.region != static_cast<int>(reg)) continue;
      // With a turntable the work object turns with the table: targets stay in the part frame and
      // the angle goes to the external axis. Without one the operator's turn about the part axis
      // (in the fixed work object) is applied to the target.
      const double angle = r.table_angle(i);
      const Eigen::Isometry3d in_wobj =
          p.turntable.present ? pose_of(t) : wobj_inv * r.table_motion(angle) * r.part_to_robot * pose_of(t);
      ProgramTarget pt;
      pt.position = in_wobj.translation();
      const TargetReach& tr = r.reach[i];
      pt.orientation = commanded_orientation(in_wobj, tr);
      pt.joints_deg = joints_to_deg(tr.joints);
      pt.conf = abb_confdata(model, tr.joints);
      pt.speed_mm_s = t.speed_mm_s;
      pt.laser = t.laser;
      pt.fine = t.fine;
      pt.dwell_s = t.dwell_s;
      pt.kind = target_kind_name(t.kind);
      pt.layer = t.layer;
      pt.table_deg = p.turntable.present ? angle / kDeg : 0.0;
      rt.targets.push_back(pt);
    }
    p.routines.push_back(std::move(rt));
  }
  return p;
}

namespace {

/// One joint move of the cell, as build_program orders them.
struct JointMove {
  Joints from, to;
  double from_table = 0, to_table = 0;  ///< table (or part) angle at either end
  bool via_home_turn = false;           ///< an operator's turn waits at the end of this move (at home)
  bool from_home = false, to_home = false;
  std::string what;
};

std::vector<JointMove> joint_moves(const RegionsResult& r, const RobotSetup& setup) {
  const RobotModel& model = robot_model(setup.model);
  const Joints home = joints_from_deg(setup.home_deg);
  const std::vector<Span> spans = region_spans(r);
  const bool table = setup.turntable.enabled;
  std::vector<JointMove> moves;
  for (std::size_t k = 0; k < spans.size(); ++k) {
    const std::size_t first = spans[k].first_ok;
    const double a_first = r.table_angle(first);
    const std::string name = fmt::format("region {}", spans[k].region + 1);
    if (k == 0) {
      // The table turns to the first angle during the move from home (the operator's part is at it).
      moves.push_back({home, r.reach[first].joints, table ? 0.0 : a_first, a_first, false, true, false, "home -> " + name});
      continue;
    }
    const std::size_t last = spans[k - 1].last_ok;
    const double a_last = r.table_angle(last);
    const std::string prev = fmt::format("region {}", spans[k - 1].region + 1);
    if (starts_from_home(r, spans, k, table, model)) {
      // To home (the table turns meanwhile; an operator turns the part with the arm there), then out.
      moves.push_back({r.reach[last].joints, home, a_last, table ? a_first : a_last, !table, false, true, prev + " -> home"});
      moves.push_back({home, r.reach[first].joints, a_first, a_first, false, true, false, "home -> " + name});
    } else {
      moves.push_back(
          {r.reach[last].joints, r.reach[first].joints, a_last, a_first, false, false, false, prev + " -> " + name});
    }
  }
  if (!spans.empty()) {
    const std::size_t last = spans.back().last_ok;
    moves.push_back({r.reach[last].joints, home, r.table_angle(last), r.table_angle(last), false, false, true,
                     fmt::format("region {} -> home", spans.back().region + 1)});
  }
  return moves;
}

}  // namespace

CellMoves cell_moves(const RegionsResult& r, const RobotSetup& setup, double manual_turn_s) {
  const RobotModel& model = robot_model(setup.model);
  const double rate = setup.turntable.speed_deg_s * kDeg;
  const bool table = setup.turntable.enabled;
  CellMoves m;
  const std::vector<JointMove> moves = joint_moves(r, setup);
  if (!moves.empty()) m.home_moves = 1;  // the program's first MoveAbsJ home, from wherever the arm stands
  for (const JointMove& mv : moves) {
    const double arm = joint_move_time_s(model, mv.from, mv.to);
    const double turn = table ? std::abs(mv.to_table - mv.from_table) / rate : 0.0;
    if (mv.to_home || mv.from_home) {
      m.home_s += std::max(arm, turn);  // the table turns meanwhile
      if (mv.to_home) ++m.home_moves;
    } else {
      m.region_change_s += std::max(arm, turn);
    }
    if (mv.via_home_turn) m.region_change_s += manual_turn_s;
  }
  return m;
}

std::vector<std::size_t> add_escapes(RegionsResult& r, const RobotSetup& setup, const EscapeParams& params) {
  std::vector<std::size_t> inserted;
  if (params.escape_mm <= 0) return inserted;
  if (!(params.step_mm > 0) || !(params.speed_mm_s > 0)) fail("escape: step and speed must be > 0");
  const RobotModel& model = robot_model(setup.model);
  const double min_j5 = setup.reach.min_j5_deg * kDeg;
  const auto& ts = r.plan.path.targets;
  // Whether the TCP pose of target-like `t` at table angle `angle` has an in-limit IK solution.
  const auto reachable = [&](const Target& t, double angle) {
    const Eigen::Isometry3d flange =
        r.table_motion(angle) * r.part_to_robot * pose_of(t) * setup.flange_to_tcp.inverse();
    for (const auto& q : inverse_branches(model, flange))
      if (q && within_limits(model, *q) && std::abs((*q)[4]) >= min_j5) return true;
    return false;
  };
  // The escape chain continued straight up the part's axis to params.lift_to_z (EscapeParams).
  const auto lift = [&](std::vector<Target> out, double angle) {
    if (!std::isfinite(params.lift_to_z) || out.empty()) return out;
    const Target top = out.back();
    const double rise = params.lift_to_z - top.position.z();
    const int n = static_cast<int>(std::ceil(rise / params.step_mm));
    out.back().fine = false;
    for (int k = 1; k <= n; ++k) {
      Target e = top;
      const Eigen::Vector3d up(0, 0, rise * k / n);
      e.position += up, e.focus += up;
      e.fine = k == n;
      if (!reachable(e, angle)) break;
      out.push_back(e);
    }
    out.back().fine = true;
    return out;
  };
  // The points out from `t` along its tool axis, nearest first, of the longest length that works.
  const auto chain = [&](const Target& t, double angle, TargetKind kind) {
    std::vector<Target> out;
    for (const double f : {1.0, 2.0 / 3.0, 1.0 / 3.0}) {
      const double len = params.escape_mm * f;
      const int n = std::max(1, static_cast<int>(std::ceil(len / params.step_mm)));
      out.clear();
      bool ok = true;
      for (int k = 1; k <= n && ok; ++k) {
        Target e = t;
        const Eigen::Vector3d back = -t.tool_axis() * (len * k / n);
        e.position += back, e.focus += back;
        e.kind = kind, e.laser = false, e.dwell_s = 0, e.slice = -1, e.touch_up = false;
        e.speed_mm_s = params.speed_mm_s;
        e.fine = k == n;
        ok = reachable(e, angle);
        out.push_back(e);
      }
      if (ok) return lift(out, angle);
    }
    out.clear();
    return out;
  };
  std::vector<Target> path;
  path.reserve(ts.size() + 16 * r.ranges.size());
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const bool first = i == 0 || ts[i - 1].region != ts[i].region;
    const bool last = i + 1 == ts.size() || ts[i + 1].region != ts[i].region;
    const double angle = r.table_angle(i);
    if (first) {
      std::vector<Target> in = chain(ts[i], angle, TargetKind::approach);
      std::reverse(in.begin(), in.end());  // outermost first: the joint move ends there
      for (Target& e : in) inserted.push_back(path.size()), path.push_back(e);
    }
    path.push_back(ts[i]);
    if (last)
      for (Target& e : chain(ts[i], angle, TargetKind::retract)) inserted.push_back(path.size()), path.push_back(e);
  }
  r.plan.path.targets = std::move(path);
  update_metrics(r.plan);
  resolve_reach(r, setup);
  return inserted;
}

std::vector<std::string> joint_move_clearance(const RegionsResult& r, const RobotSetup& setup, const SurfaceModel& model,
                                              const HeadBody& head, double clearance_mm) {
  const RobotModel& robot = robot_model(setup.model);
  std::vector<std::string> out;
  for (const JointMove& mv : joint_moves(r, setup)) {
    double step = 0;
    for (int j = 0; j < 6; ++j) step = std::max(step, std::abs(mv.to[j] - mv.from[j]));
    step = std::max(step, std::abs(mv.to_table - mv.from_table));
    const int n = std::max(1, static_cast<int>(std::ceil(step / kDeg)));
    double worst = 1e300;
    for (int s = 0; s <= n; ++s) {
      const double u = double(s) / n;
      Joints q;
      for (int j = 0; j < 6; ++j) q[j] = mv.from[j] + u * (mv.to[j] - mv.from[j]);
      const double angle = mv.from_table + u * (mv.to_table - mv.from_table);
      // The head in the part frame, the table (or the part) at its angle.
      const Eigen::Isometry3d to_part = (r.table_motion(angle) * r.part_to_robot).inverse();
      const Eigen::Isometry3d tcp = to_part * forward(robot, q) * setup.flange_to_tcp;
      const Eigen::Vector3d z = tcp.linear().col(2);
      const Eigen::Vector3d a0 = tcp.translation() - head.focal_mm * z;
      worst = std::min(worst, head_model_clearance(model, a0, -z, head.length_mm, head.radius_mm));
    }
    if (worst < clearance_mm)
      out.push_back(worst < -head.radius_mm
                        ? fmt::format("joint move {}: the laser head passes through the part ({:.0f} mm inside)", mv.what,
                                      -(worst + head.radius_mm))
                    : worst < 0
                        ? fmt::format("joint move {}: the laser head's body cuts {:.0f} mm into the part", mv.what, -worst)
                        : fmt::format("joint move {}: the laser head passes {:.0f} mm from the part (clearance {} mm)",
                                      mv.what, worst, clearance_mm));
  }
  return out;
}

}  // namespace cleanpath
