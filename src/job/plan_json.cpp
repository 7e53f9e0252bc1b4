#include "cleanpath/job/plan_json.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "cleanpath/core/time.hpp"
#include "cleanpath/job/verdict.hpp"
#include "cleanpath/report/html.hpp"
#include "cleanpath/robot/kinematics.hpp"

namespace cleanpath {
namespace {
using nlohmann::json;

json vec3(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json quat(const Eigen::Quaterniond& q) { return json::array({q.w(), q.x(), q.y(), q.z()}); }
json mat4(const Eigen::Isometry3d& m) {
  json a = json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) a.push_back(m.matrix()(r, c));
  return a;
}
/// A job value (YAML text) as a JSON value: numbers, booleans, null, lists as themselves, else text.
json job_value(const std::string& text) {
  json v = json::parse(text, nullptr, false);
  if (v.is_discarded()) return text;
  return v;
}
/// Target i as commanded, robot frame: the TCP (focal point) and the tool orientation, with the
/// region's turn and the solver's roll when the robot stage ran.
std::pair<Eigen::Vector3d, Eigen::Quaterniond> robot_pose(const JobResult& r, std::size_t i) {
  const Target& t = r.plan.path.targets[i];
  if (r.robot) {
    const Eigen::Isometry3d tb = r.robot->tcp_in_base(i);
    return {tb.translation(), commanded_orientation(tb, r.robot->reach[i])};
  }
  Eigen::Quaterniond q = (Eigen::Quaterniond(r.part_to_robot.linear()) * t.orientation).normalized();
  if (q.w() < 0) q.coeffs() *= -1;
  return {r.part_to_robot * t.focus, q};
}

}  // namespace

json plan_to_json(const JobResult& r, const JobConfig& job, const PlanJsonOptions& o) {
  const Plan& plan = r.plan;
  json j;
  j["format"] = "cleanpath-plan";
  j["schema_version"] = report::kPlanSchemaVersion;
  if (!o.version.empty()) j["cleanpath_version"] = o.version;
  if (o.timestamp) j["created"] = utc_timestamp();
  j["scan"] = {{"file", r.scan_name}, {"points", r.scan_points}};
  j["units"] = "mm";
  j["frames"] = {{"scan_to_part", mat4(r.frame.scan_to_part)}, {"part_to_robot", mat4(r.part_to_robot)}};
  j["axis"] = {{"direction_scan", vec3(r.frame.axis_scan)}, {"origin_scan", vec3(r.frame.origin_scan)},
               {"method", r.frame.method}, {"fit_rms_mm", r.frame.fit_rms_mm}, {"height_mm", r.frame.height_mm}};

  json stages = json::array();
  for (const StageStats& s : r.stages) {
    json st = {{"name", s.name}, {"points_in", s.points_in}, {"points_out", s.points_out}};
    if (o.timestamp) st["seconds"] = s.seconds;  // wall times: left out with timestamps, for byte-identical reruns
    stages.push_back(st);
  }
  j["stages"] = stages;

  // Layers with their slices (part frame).
  json layers = json::array();
  for (const Layer& L : r.slices.layers) {
    json sl = json::array();
    for (const CleaningPoint& cp : plan.points) {
      if (cp.layer != L.index || cp.slice < 0) continue;  // (slice -1: a point the planner added on a small ring)
      const Slice& s = r.slices.slices[static_cast<std::size_t>(cp.slice)];
      sl.push_back({{"id", s.id}, {"sector", s.sector}, {"points", s.points.size()}, {"area_mm2", s.area_mm2},
                    {"centroid", vec3(cp.centroid)}, {"cleaning_point", vec3(cp.point)}, {"normal", vec3(cp.normal)},
                    {"correction_mm", cp.correction_mm}});
    }
    layers.push_back({{"index", L.index}, {"z_min", L.z_min}, {"z_max", L.z_max}, {"slant_mm", L.slant_mm},
                      {"circumference_mm", L.circumference_mm}, {"sectors", L.sectors}, {"slices", sl},
                      {"ring_z", std::isfinite(L.ring_z) ? json(L.ring_z) : json(nullptr)}});
  }
  j["layers"] = layers;
  json passes = json::array();
  for (const LayerPlan& lp : plan.layers)
    passes.push_back({{"layer", lp.layer}, {"region", lp.region}, {"closed", lp.closed}, {"stepped", lp.stepped},
                      {"reversed", lp.reversed}, {"first_target", lp.first_target}, {"end_target", lp.end_target}});
  j["passes"] = passes;

  json targets = json::array();
  for (std::size_t i = 0; i < plan.path.targets.size(); ++i) {
    const Target& t = plan.path.targets[i];
    const auto [position, q] = robot_pose(r, i);
    json e = {{"index", i},
              {"position", vec3(position)},
              {"quaternion", quat(q)},
              {"position_part", vec3(t.focus)},
              {"tool_point_part", vec3(t.position)},
              {"tool_axis_part", vec3(t.tool_axis())},
              {"layer", t.layer},
              {"region", t.region},
              {"slice", t.slice},
              {"kind", target_kind_name(t.kind)},
              {"speed_mm_s", t.speed_mm_s},
              {"laser", t.laser},
              {"fine", t.fine}};
    if (t.dwell_s > 0) e["dwell_s"] = t.dwell_s;
    if (t.touch_up) e["touch_up"] = true;
    if (t.kind == TargetKind::clean && i < r.coverage.target_measured.size()) {
      e["measured"] = r.coverage.target_measured[i] != 0;
      if (std::isfinite(r.coverage.target_standoff_mm[i])) e["standoff_mm"] = r.coverage.target_standoff_mm[i];
    }
    if (r.robot) {
      const TargetReach& tr = r.robot->reach[i];
      e["reachable"] = tr.reachable;
      if (tr.reachable) {
        const auto d = joints_to_deg(tr.joints);
        e["joints_deg"] = json::array({d[0], d[1], d[2], d[3], d[4], d[5]});
        e["roll_deg"] = tr.roll_rad * 180 / std::numbers::pi;
      }
      if (r.robot_setup.turntable.enabled) e["table_deg"] = r.robot->table_angle(i) * 180 / std::numbers::pi;
    }
    targets.push_back(e);
  }
  j["targets"] = targets;

  const PlanMetrics& m = plan.metrics;
  const ProcessRates& pr = plan.rates;
  j["process"] = {{"mode", cleaning_mode_name(job.plan.process.mode)},
                  {"tcp_speed_mm_s", pr.tcp_speed_mm_s},
                  {"spot_pitch_mm", pr.spot_pitch_mm},
                  {"line_pitch_mm", pr.line_pitch_mm},
                  {"line_rate_hz", pr.line_rate_hz},
                  {"area_rate_mm2_s", pr.area_rate_mm2_s},
                  {"dwell_s", pr.dwell_s},
                  {"pulse_mj", pr.pulse_mj},
                  {"fluence_j_cm2", pr.fluence_j_cm2},
                  {"peak_power_mw", pr.peak_power_mw}};
  j["metrics"] = {{"surface_area_m2", m.surface_area_m2},
                  {"cycle_time_s", m.cycle_time_s},
                  {"clean_time_s", m.clean_time_s},
                  {"clean_length_mm", m.clean_length_mm},
                  {"efficiency_m2_per_h", m.efficiency_m2_per_h},
                  {"laser_on_rate_m2_per_h", m.laser_on_rate_m2_per_h},
                  {"covered_area_m2", m.covered_area_m2},
                  {"cell_cycle_time_s", m.cell_cycle_time_s},
                  {"region_change_s", m.region_change_s},
                  {"home_move_s", m.home_move_s},
                  {"ideal_area_rate_m2_per_h", m.ideal_area_rate_m2_per_h},
                  {"paper_efficiency_m2_per_h", 2.94},
                  {"utilisation", m.utilisation},
                  {"targets", m.targets},
                  {"clean_targets", m.clean_targets},
                  {"layers", r.slices.layers.size()},
                  {"slices", r.slices.slices.size()},
                  {"max_projection_mm", m.max_correction_mm},
                  {"mean_projection_mm", m.mean_correction_mm}};
  const CoverageResult& cv = r.coverage;
  j["metrics"]["coverage_fraction"] = cv.coverage_fraction;
  j["metrics"]["overlap_fraction"] = cv.overlap_fraction;
  j["metrics"]["max_gap_mm"] = cv.max_gap_mm;
  j["metrics"]["standoff_error_mm"] = {{"max", cv.standoff_error_mm.max}, {"rms", cv.standoff_error_mm.rms}};
  j["metrics"]["incidence_deg"] = {{"max", cv.incidence_deg.max}, {"rms", cv.incidence_deg.rms}};
  j["metrics"]["layer_coverage"] = r.layer_coverage;
  j["metrics"]["apex_coverage"] = r.apex_coverage;
  j["metrics"]["part_coverage_fraction"] = cv.part_coverage_fraction;
  j["metrics"]["model_area_m2"] = cv.model_area_m2;
  j["metrics"]["measured_area_m2"] = cv.measured_area_m2;
  j["metrics"]["unmeasured_targets"] = cv.unmeasured_targets;
  j["metrics"]["unscanned_laser_off_targets"] = plan.unscanned_off_targets;
  j["surface_model"] = {{"fit_rms_mm", r.model ? r.model->fit_rms_mm() : 0.0},
                        {"point_spacing_mm", r.model ? r.model->spacing_mm() : 0.0},
                        {"gap_threshold_mm", r.model ? r.model->gap_threshold_mm() : 0.0}};
  j["unscanned"] = {{"area_m2", r.unscanned.area_m2},
                    {"azimuth_begin_deg", r.unscanned.azimuth_begin_deg},
                    {"azimuth_end_deg", r.unscanned.azimuth_end_deg},
                    {"z_min_mm", r.unscanned.z_min_mm},
                    {"z_max_mm", r.unscanned.z_max_mm},
                    {"policy", unscanned_name(job.plan.unscanned)},
                    {"arcs", plan.arcs_from_unscanned}};
  if (r.robot) {
    const RegionsResult& rb = *r.robot;
    j["metrics"]["reachable_fraction"] = rb.reachable_fraction;
    j["metrics"]["min_j5_deg"] = rb.min_j5_deg;
    j["metrics"]["min_limit_margin_deg"] = rb.min_limit_margin_deg;
    j["metrics"]["max_joint_step_deg"] = rb.max_step_deg;
    j["metrics"]["max_joint_step_laser_on_deg"] = rb.max_step_laser_on_deg;
    j["metrics"]["max_joint_step_laser_off_deg"] = rb.max_step_laser_off_deg;
    j["metrics"]["joint_jumps"] = rb.jumps;
    j["metrics"]["laser_on_joint_jumps"] = rb.laser_on_jumps;
    json regions = json::array();
    for (std::size_t k = 0; k < rb.ranges.size(); ++k)
      regions.push_back({{"index", k},
                         {"azimuth_begin_deg", rb.ranges[k].begin * 180 / std::numbers::pi},
                         {"azimuth_end_deg", rb.ranges[k].end * 180 / std::numbers::pi},
                         {"turn_deg", rb.turn_rad[k] * 180 / std::numbers::pi}});
    const Eigen::Isometry3d& tcp = r.robot_setup.flange_to_tcp;
    const Eigen::Quaterniond tq(tcp.linear());
    j["robot"] = {{"model", r.robot_setup.model},
                  {"tcp", json::array({tcp.translation().x(), tcp.translation().y(), tcp.translation().z(), tq.w(), tq.x(),
                                       tq.y(), tq.z()})},
                  {"base_to_wobj", mat4(r.part_to_robot)},
                  {"regions", regions},
                  {"calibration", job.robot.calibration_source}};
    if (!r.nominal_placement.empty()) {  // robot.placement: a nominal cell (issue 18)
      j["robot"]["calibrated"] = false;
      j["robot"]["placement"] = r.nominal_placement;
      j["robot"]["not_calibrated"] = not_calibrated_line(r.nominal_placement);
    }
  }
  if (r.placement_advice) {
    const PlacementAdvice& a = *r.placement_advice;
    j["placement_advice"] = {{"closer_mm", a.closer_mm},     {"up_mm", a.up_mm},     {"distance_mm", a.distance_mm},
                             {"height_mm", a.height_mm},     {"regions", a.regions}, {"part_to_robot", mat4(a.part_to_robot)},
                             {"text", a.text}};
  }
  // The verdict and what the operator reads first (job/verdict.hpp).
  const std::vector<std::string> names = program_target_names(r);
  json viol = json::array();
  for (const Violation& v : r.safety.violations)
    viol.push_back({{"target", v.target},
                    {"target_name", v.target < names.size() ? names[v.target] : std::string()},
                    {"check", v.check},
                    {"detail", v.detail}});
  json patches = json::array();
  for (const UncoveredPatch& u : r.uncovered)
    patches.push_back({{"area_mm2", u.area_mm2},
                       {"centre", json::array({u.centre.x(), u.centre.y(), u.centre.z()})},
                       {"azimuth_deg", json::array({u.azimuth_begin_deg, u.azimuth_end_deg})},
                       {"z_mm", json::array({u.z_min_mm, u.z_max_mm})}});
  j["safety"] = {{"ok", r.safety.ok()},
                 {"summary", r.safety.summary()},
                 {"violations", viol},
                 {"plan_failures", r.safety.plan_failures},
                 {"min_coverage", job.safety.min_coverage}};
  j["uncovered"] = patches;
  {
    const OuterSkinResult& o = r.outer_skin;
    j["outer_skin"] = {{"applied", o.applied},         {"second_sheet", o.second_sheet},       {"points_in", o.points_in},
                       {"removed_inside", o.removed_inside}, {"removed_below", o.removed_below},
                       {"removed_area_m2", o.removed_area_m2}, {"wall_mm", o.wall_mm},         {"cut_mm", o.cut_mm}};
  }
  {
    const BaseFit& b = r.base;
    j["base"] = {{"found", b.found},           {"rim_shift_mm", b.rim_z},   {"rim_radius_mm", b.rim_radius_mm},
                 {"tilt_deg", b.tilt_deg},     {"sectors", b.sectors},      {"noise_mm", b.noise_mm},
                 {"bin_mm", b.bin_mm},         {"below_mm", b.below_mm},    {"restored_points", b.restored}};
    j["stand"] = {{"removed_points", b.removed}, {"depth_below_rim_mm", b.removed_depth_mm},
                  {"max_radius_mm", b.removed_max_radius_mm}, {"skin_stops_at", b.stop},
                  {"outer_skin_below_points", r.outer_skin.removed_below}};
    const RemovalCheck& m = r.removal;
    j["removed"] = {{"part_points", m.part_points},
                    {"removed_points", m.removed_points},
                    {"inner_sheet_points", m.inner_sheet_points},
                    {"part_removed_points", m.part_removed_points},
                    {"part_removed_fraction", m.part_removed_fraction},
                    {"skin_continues_to_mm", m.skin_continues_to_mm},
                    {"max_removed_fraction", job.safety.max_removed_fraction},
                    {"refused", m.refused}};
  }
  j["touch_up"] = {{"enabled", r.touch_up_enabled}, {"min_mm2", r.touch_up_min_mm2}, {"patches", r.touch_up.spots},
                   {"arcs", r.touch_up.arcs}, {"targets", r.touch_up.targets}, {"clean_length_mm", r.touch_up.clean_length_mm},
                   {"rounds", r.touch_up_coverage.size()}, {"coverage_after_rounds", r.touch_up_coverage},
                   {"skipped_patches", r.touch_up.skipped_spots}, {"skipped_area_mm2", r.touch_up.skipped_area_mm2},
                   {"skipped_length_mm", r.touch_up.skipped_length_mm}};
  if (r.robot) {
    const TurntableSetup& t = r.robot_setup.turntable;
    const auto& h = r.robot_setup.home_deg;
    json cell = {{"description", describe_cell(r)},
                 {"home_deg", json::array({h[0], h[1], h[2], h[3], h[4], h[5]})},
                 {"home_moves", r.cell.home_moves},
                 {"home_move_s", r.cell.home_s},
                 {"region_change_s", r.cell.region_change_s}};
    if (t.enabled) {
      json m = json::array();
      for (int row = 0; row < 4; ++row)
        for (int col = 0; col < 4; ++col) m.push_back(r.robot->base_to_table.matrix()(row, col));
      cell["turntable"] = {{"unit", t.unit},
                           {"mode", t.coordinated ? "coordinated" : "indexed"},
                           {"base_to_table", m},
                           {"limits_deg", json::array({t.min_deg, t.max_deg})},
                           {"speed_deg_s", t.speed_deg_s}};
    } else {
      cell["turntable"] = nullptr;
    }
    j["cell"] = cell;
  }
  j["verdict"] = verdict_name(job_verdict(r, o.force));
  j["programs"] = programs_written(r, job, o.force);
  if (o.program) {
    json turns = json::array();
    for (const TurnStep& t : turn_steps(*o.program))
      turns.push_back({{"routine", t.routine}, {"turn_deg", t.turn_deg}, {"turntable", t.turntable},
                       {"instruction", t.instruction}});
    j["turns"] = turns;
  }

  json notes = json::array();
  for (const auto& n : r.slices.merged_notes) notes.push_back(n);
  for (const auto& n : plan.notes) notes.push_back(n);
  if (r.robot)
    for (const auto& n : r.robot->notes) notes.push_back(n);
  if (plan.unscanned_off_targets > 0)
    notes.push_back(fmt::format("{} cleaning targets lie over unscanned surface: laser off there (plan.unscanned = skip)",
                                plan.unscanned_off_targets));
  if (cv.unmeasured_targets > 0)
    notes.push_back(fmt::format("{} laser-on cleaning targets lie over unscanned surface (beyond plan.bridge_gap_mm): "
                                "judged against the fitted surface model{}",
                                cv.unmeasured_targets,
                                job.plan.unscanned == UnscannedPolicy::revolve ? " (plan.unscanned = revolve)" : ""));
  if (!job.robot.scan_to_robot && !job.robot.placement) notes.push_back("no robot.calibration: reachability not checked and no robot program written");
  j["notes"] = notes;
  json jobj = json::object();
  for (const auto& [k, v] : job_values(job)) jobj[k] = job_value(v);
  j["job"] = jobj;
  json changed = json::array();
  for (const auto& [k, v] : job_changes(job)) changed.push_back({{"key", k}, {"value", job_value(v)}});
  j["job_changed"] = changed;
  if (!job.source.empty()) j["job_file"] = job.source.string();
  return j;
}

std::string trajectory_csv(const JobResult& r) {
  std::string s = "index,kind,layer,region,slice,x,y,z,qw,qx,qy,qz,speed_mm_s,laser,fine,dwell_s\n";
  const auto& ts = r.plan.path.targets;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const Target& t = ts[i];
    const auto [p, q] = robot_pose(r, i);
    s += fmt::format("{},{},{},{},{},{:.4f},{:.4f},{:.4f},{:.9f},{:.9f},{:.9f},{:.9f},{:.3f},{},{},{:.3f}\n", i,
                     target_kind_name(t.kind), t.layer, t.region, t.slice, p.x(), p.y(), p.z(), q.w(), q.x(), q.y(),
                     q.z(), t.speed_mm_s, t.laser ? 1 : 0, t.fine ? 1 : 0, t.dwell_s);
  }
  return s;
}

}  // namespace cleanpath
