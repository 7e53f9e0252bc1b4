#include "cleanpath/job/verdict.hpp"

#include <fmt/format.h>

#include <cmath>
#include <map>

#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace {
const std::vector<Target>& program_targets(const JobResult& r) {
  return r.robot ? r.robot->plan.path.targets : r.plan.path.targets;  // build_program reads the robot's plan
}
}  // namespace

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::pass: return "pass";
    case Verdict::refused: return "refused";
    case Verdict::forced: return "forced";
  }
  return "refused";
}

Verdict job_verdict(const JobResult& r, bool force) {
  if (r.safety.ok()) return Verdict::pass;
  return force ? Verdict::forced : Verdict::refused;
}

std::vector<std::string> programs_written(const JobResult& r, const JobConfig& job, bool force) {
  if (!r.robot || job_verdict(r, force) == Verdict::refused) return {};
  if (!(job.robot.turntable && job.turntable.coordinated)) return job.output.formats;
  // A coordinated turntable: KRL (no external-kinematics base set up) and URScript (no external
  // axis) cannot run it (post/krl.hpp, urscript.hpp); the plan's notes say so.
  std::vector<std::string> out;
  for (const std::string& f : job.output.formats)
    if (f != "krl" && f != "urscript") out.push_back(f);
  return out;
}

std::vector<std::string> program_target_names(const JobResult& r) {
  const std::vector<Target>& ts = program_targets(r);
  const int regions = r.robot ? static_cast<int>(r.robot->ranges.size()) : 1;
  const auto region_of = [&](const Target& t) { return r.robot ? t.region : 0; };
  // Routine of each region: its rank among the regions that hold targets (build_program skips
  // empty regions and targets outside every region).
  std::map<int, std::size_t> routine, count;
  for (const Target& t : ts)
    if (region_of(t) >= 0 && region_of(t) < regions) routine.emplace(region_of(t), 0);
  std::size_t k = 0;
  for (auto& [region, rt] : routine) rt = k++;
  std::vector<std::string> names;
  names.reserve(ts.size());
  for (const Target& t : ts) {
    const auto it = routine.find(region_of(t));
    names.push_back(it == routine.end() ? std::string() : rapid_target_name(it->second, count[it->first]++));
  }
  return names;
}

std::string target_label(const std::vector<std::string>& names, std::size_t target) {
  if (target < names.size() && !names[target].empty()) return names[target];
  return fmt::format("#{} (in no routine)", target);
}

void check_target_names(const JobResult& r, const Program& p) {
  const std::vector<Target>& ts = program_targets(r);
  const int regions = r.robot ? static_cast<int>(r.robot->ranges.size()) : 1;
  std::map<int, std::size_t> per_region;
  for (const Target& t : ts)
    if (t.region >= 0 && t.region < regions) ++per_region[t.region];
  bool ok = per_region.size() == p.routines.size();
  std::size_t k = 0;
  for (auto it = per_region.begin(); ok && it != per_region.end(); ++it, ++k)
    ok = p.routines[k].targets.size() == it->second;
  if (!ok)
    fail(fmt::format("internal error: the program's {} routines do not hold the plan's targets region by region "
                     "(target names would be wrong)",
                     p.routines.size()));
}

std::vector<TurnStep> turn_steps(const Program& p) {
  std::vector<TurnStep> out;
  for (const Routine& rt : p.routines) {
    TurnStep s{rt.name, rt.turn_deg, p.turntable.present, {}};
    if (p.turntable.present && p.turntable.coordinated)
      s.instruction = fmt::format("Run {}: the turntable {} turns with each ring.", rt.name, p.turntable.unit);
    else if (p.turntable.present)
      s.instruction = fmt::format("Run {}: the turntable {} turns the part to {:.2f} deg.", rt.name, p.turntable.unit,
                                  rt.turn_deg);
    else if (p.routines.size() == 1)
      s.instruction = fmt::format("Run {} (no turn).", rt.name);
    else
      s.instruction = fmt::format("Turn the part to {:.2f} deg (mark at 0 deg), then run {}.", rt.turn_deg, rt.name);
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace cleanpath
