#include "cleanpath/job/pipeline.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <limits>
#include <tuple>
#include <cmath>

#include <fmt/format.h>

#include "cleanpath/align/align.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/log.hpp"
#include "cleanpath/plan/touch_up.hpp"

namespace cleanpath {
namespace {
double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

void check_part_size(const PointCloud& cloud, const std::string& name, const PartSizeLimits& limits, bool check_max) {
  if (cloud.empty()) return;
  const double extent = bounding_box(cloud).extent().maxCoeff();
  if (extent >= limits.min_mm && (extent <= limits.max_mm || !check_max)) return;
  // Which unit would put the part in range? The file's numbers are extent / read_unit_mm.
  struct Unit {
    const char* name;
    double mm;
  };
  constexpr Unit kUnits[] = {{"mm", 1.0}, {"m", 1000.0}, {"in", 25.4}};
  std::string hint;
  for (const Unit& to : kUnits) {
    if (std::abs(to.mm - limits.read_unit_mm) < 1e-9) continue;
    const double e = extent / limits.read_unit_mm * to.mm;  // the same numbers read in `to`
    if (e >= limits.min_mm && e <= limits.max_mm)
      hint += fmt::format("; if the file is in {} (it would measure {:.0f} mm), read it with --units {}", to.name, e,
                          to.name);
  }
  const bool small = extent < limits.min_mm;
  fail(name, fmt::format("the part measures {:.4g} mm across{}, {} than {} = {} mm, {}{}", extent,
                         check_max ? " (after the outlier removal)" : "", small ? "less" : "more", small ? "scan.min_size_mm" : "scan.max_size_mm",
                         small ? limits.min_mm : limits.max_mm,
                         small ? "too small for a radome" : "larger than any robot cell", hint));
}

PlanParams effective_plan_params(const JobConfig& job) {
  PlanParams p = job.plan;
  p.process.line_mm = job.segment.h_mm;
  p.process.field_w_mm = job.segment.w_mm;
  return p;
}

void check_calibration_limit(const JobConfig& job) {
  if (!job.robot.scan_to_robot || !job.robot.calibration_rms_mm) return;
  const double rms = *job.robot.calibration_rms_mm, limit = job.safety.max_calibration_rms_mm;
  if (rms > limit)
    throw Error(job.robot.calibration_source,
                fmt::format("the calibration's RMS residual {:.4g} mm is above safety.max_calibration_rms_mm = {} mm{}: "
                            "every focal point may be that far off the part; recalibrate (cleanpath calibrate) or raise "
                            "the limit",
                            rms, limit, job.source.empty() ? "" : fmt::format(" (job {})", job.source.string())));
}

void check_robot_frame(const JobConfig& job) {
  if (job.robot.scan_to_robot && job.robot.placement)
    throw Error(job.source.empty() ? std::filesystem::path(job.robot.placement_source) : job.source,
                fmt::format("robot.calibration ({}) and robot.placement ({}) are both set: a calibrated cell needs no "
                            "nominal placement; set one of them to null",
                            job.robot.calibration_source, job.robot.placement_source));
}

std::string not_calibrated_line(const std::string& placement_source) {
  return fmt::format("NOT CALIBRATED: nominal placement from {}", placement_source);
}

std::pair<const char*, const char*> stage_units(const std::string& stage) {
  if (stage == "voxel_grid" || stage == "outlier_removal" || stage == "outer_skin" || stage == "align" ||
      stage == "base")
    return {"points", "points"};
  if (stage == "segment") return {"points", "slices"};
  if (stage == "plan") return {"slices", "targets"};
  if (stage == "robot") return {"targets", "regions"};
  if (stage == "verify") return {"targets", "violations"};
  return {"", ""};
}

namespace {

/// The base step (align/base.hpp) in the pipeline: the rim found on the part with the points the
/// outlier removal dropped beside it (it thins the skin towards its edge: a boundary point's
/// neighbours all lie on one side; in a clean 120 k point scan the bottom 6 mm of the wall were all
/// but gone, and align's base estimate 9 mm too high); the frame moved onto the rim, what lies below
/// it removed from pre.cloud and part, the dropped points on the wall in the rim band taken back.
/// Returns the removed points in the final part frame.
std::vector<Eigen::Vector3f> cut_at_rim(JobResult& r) {
  std::vector<Eigen::Vector3f> removed;
  const std::size_t n_part = r.part.size();
  const Eigen::Isometry3f to_part = r.frame.scan_to_part.cast<float>();
  std::vector<Eigen::Vector3f> dropped;
  dropped.reserve(r.pre.dropped.size());
  for (const Eigen::Vector3f& d : r.pre.dropped) dropped.push_back(to_part * d);
  r.base = fit_base(r.part, BaseParams{}, dropped);
  if (!r.base.found) return removed;
  // What the base removes of the part (fit_base counts the part's points, not the dropped ones).
  const auto dz = Eigen::Vector3f(0, 0, static_cast<float>(r.base.rim_z));
  std::vector<std::uint8_t> keep(r.base.keep.begin(), r.base.keep.begin() + static_cast<std::ptrdiff_t>(n_part));
  for (std::size_t i = 0; i < n_part; ++i)
    if (!keep[i]) removed.push_back(r.part.positions[i] - dz);
  if (r.base.removed > 0) r.pre.cloud.filter(keep);
  // The dropped points on the wall in the rim band go back into the cloud (normal: radial).
  const Eigen::Matrix3f to_scan = r.frame.scan_to_part.linear().transpose().cast<float>();
  for (std::size_t k = 0; k < dropped.size(); ++k) {
    const Eigen::Vector3f& p = dropped[k];
    if (!r.base.keep[n_part + k] || p.z() > r.base.band_top_z) continue;
    r.pre.cloud.positions.push_back(r.pre.dropped[k]);
    if (r.pre.cloud.has_normals()) r.pre.cloud.normals.push_back(to_scan * Eigen::Vector3f(p.x(), p.y(), 0).normalized());
    if (r.pre.cloud.has_colors()) r.pre.cloud.colors.push_back(Rgb{});
    if (r.pre.cloud.has_intensity()) r.pre.cloud.intensity.push_back(0.0f);
    ++r.base.restored;
  }
  if (r.base.restored > 0) r.pre.cloud.faces.clear();
  r.base.keep.clear();
  move_origin_to_rim(r.frame, r.base);
  r.part = to_part_frame(r.pre.cloud, r.frame);
  if (r.base.removed > 0 || r.base.restored > 0) log::info("{}", r.base.summary());
  return removed;
}

/// Escape moves that clear the part (robot/regions.hpp add_escapes). Where a joint move with robot.escape_mm escapes comes closer to the part than
/// safety.clearance_mm, longer escapes along the tool axis (1.5, 2 and 3 times, each shortened where
/// the arm cannot reach it), then the same lifted up the part's axis to above the apex, are tried and
/// the first that clears every move is kept (a first part of issue 27's route search: the default
/// demo's home move from its last region cut 26 mm into the part once the lowest ring reached the
/// true rim, and longer escapes alone made it worse). None clearing: the configured one, and the
/// gate says which move. r.robot and r.plan take the chosen path. Returns the inserted indices and
/// the chosen path's joint-move clearance failures (the gate's, which need not be computed again).
struct ClearEscapes {
  std::vector<std::size_t> added;
  std::vector<std::string> move_failures;
};
ClearEscapes add_clear_escapes(JobResult& r, const JobConfig& job) {
  const HeadBody head{job.plan.focal_mm, job.tool.head_length_mm, job.tool.head_radius_mm};
  std::optional<RegionsResult> chosen;
  ClearEscapes out;
  double used = job.robot.escape_mm;
  // The lifted escapes end above the apex by the head's length and the clearance (EscapeParams::lift_to_z).
  const double above = r.model->top_z() + job.tool.head_length_mm + job.safety.clearance_mm;
  bool lifted = false, clear = false;
  double previous = -1;
  for (int attempt = 0; attempt < 8 && !clear; ++attempt) {
    const bool lift = attempt >= 4;
    const double f = std::array<double, 4>{1.0, 1.5, 2.0, 3.0}[static_cast<std::size_t>(attempt % 4)];
    EscapeParams ep{std::min(job.robot.escape_mm * f, 2000.0), 50, job.plan.travel_speed_mm_s};
    if (attempt % 4 != 0 && ep.escape_mm == previous) continue;  // clamped to the longest: tried already
    previous = ep.escape_mm;
    if (lift) ep.lift_to_z = above;
    RegionsResult trial = *r.robot;
    std::vector<std::size_t> add = add_escapes(trial, r.robot_setup, ep);
    std::vector<std::string> failures = joint_move_clearance(trial, r.robot_setup, *r.model, head, job.safety.clearance_mm);
    clear = failures.empty();
    if (!chosen || clear) {
      chosen = std::move(trial), used = ep.escape_mm, lifted = lift;
      out.added = std::move(add), out.move_failures = std::move(failures);
    }
  }
  *r.robot = std::move(*chosen);
  r.plan = r.robot->plan;
  if (used != job.robot.escape_mm || lifted)
    r.plan.notes.push_back(fmt::format("escape: the joint moves clear the part with {:.0f} mm escapes along the tool axis{} "
                                        "(robot.escape_mm {:.0f} alone passed closer than safety.clearance_mm {:.0f})",
                                        used, lifted ? fmt::format(", lifted up the axis to {:.0f} mm", above) : "",
                                        job.robot.escape_mm, job.safety.clearance_mm));
  return out;
}

}  // namespace

RemovalCheck check_removals(const PointCloud& part, const std::vector<Eigen::Vector3f>& removed,
                            const OuterSkinResult& outer_skin, double max_fraction) {
  RemovalCheck c;
  c.part_points = part.size();
  c.removed_points = removed.size();
  c.inner_sheet_points = outer_skin.second_sheet ? outer_skin.removed_inside : 0;
  // Removed from the inside without a second sheet to show for it (outer_skin on): part of the part.
  const std::size_t inside_unexplained = outer_skin.second_sheet ? 0 : outer_skin.removed_inside;
  c.part_removed_points = inside_unexplained;
  if (!removed.empty()) {
    PointCloud all;
    all.positions = part.positions;
    all.positions.insert(all.positions.end(), removed.begin(), removed.end());
    const BaseFit again = fit_base(all);
    // The skin goes on below the rim by more than a few bins: what lies on it was the part.
    if (again.found && again.rim_z < -std::max(20.0, 5 * again.bin_mm)) {
      c.skin_continues_to_mm = again.rim_z;
      for (std::size_t k = 0; k < removed.size(); ++k)
        c.part_removed_points += again.keep[part.size() + k] != 0;
    }
  }
  const double denom = static_cast<double>(c.part_points + c.part_removed_points);
  c.part_removed_fraction = denom > 0 ? static_cast<double>(c.part_removed_points) / denom : 0;
  c.refused = c.part_removed_fraction > max_fraction;
  return c;
}

std::string RemovalCheck::describe(double area_per_point_mm2, double max_fraction) const {
  std::string s = fmt::format("removed: {} of {} points ({:.0f} %, ~{:.3f} m2) were part of the part", part_removed_points,
                              part_points + part_removed_points, 100 * part_removed_fraction,
                              1e-6 * area_per_point_mm2 * static_cast<double>(part_removed_points));
  if (skin_continues_to_mm < 0)
    s += fmt::format(" (the skin continues {:.0f} mm below the rim the plan starts at: the outer-skin or base step cut the part there)",
                     -skin_continues_to_mm);
  if (refused)
    s += fmt::format("; over safety.max_removed_fraction {:.2f}: refused (set it to 1 to plan what is left anyway, or "
                     "preprocess.outer_skin=off)", max_fraction);
  return s;
}

JobResult run_pipeline(const PointCloud& scan, const JobConfig& job, const std::string& scan_name,
                       const StageEvents& events) {
  using Clock = std::chrono::steady_clock;
  const auto begin = [&](const char* name) {
    if (events.begin) events.begin(name);
  };
  // Every parameter first: a bad value stops before any work.
  check_robot_frame(job);
  check_calibration_limit(job);
  validate(job.preprocess);
  validate(job.outer_skin);
  validate(job.segment);
  PlanParams plan_params = effective_plan_params(job);
  validate(plan_params);
  if (scan.empty()) fail(scan_name, "the scan has no points");
  // Too small before anything (outliers only make the box larger), too large after the outlier
  // removal (a stray point far away must not refuse a good scan).
  check_part_size(scan, scan_name, job.part_size, false);

  JobResult r;
  r.scan_name = scan_name;
  r.scan_points = scan.size();
  begin("preprocess");
  r.pre = preprocess(scan, job.preprocess);
  r.stages = r.pre.stages;
  const auto ended = [&](StageStats st) {
    r.stages.push_back(std::move(st));
    if (events.end) events.end(r.stages.back());
  };
  if (events.end)
    for (const StageStats& st : r.stages) events.end(st);
  check_part_size(r.pre.cloud, scan_name, job.part_size, true);

  // Hollow shells (issue 17): the outer skin only, before the axis is fitted on it.
  if (job.outer_skin.mode != OuterSkinMode::off) {
    begin("outer_skin");
    r.outer_skin = extract_outer_skin(r.pre.cloud, job.outer_skin, job.align);
    ended({"outer_skin", r.pre.cloud.size(), r.outer_skin.cloud.size(), r.outer_skin.seconds});
    if (r.outer_skin.applied || r.outer_skin.second_sheet) log::info("{}", r.outer_skin.summary());
    if (r.outer_skin.applied) r.pre.cloud = std::move(r.outer_skin.cloud);
    r.outer_skin.cloud = PointCloud{};
  }

  begin("align");
  auto t0 = Clock::now();
  r.frame = align(r.pre.cloud, job.align);
  r.part = to_part_frame(r.pre.cloud, r.frame);
  ended({"align", r.pre.cloud.size(), r.part.size(), since(t0)});

  // The base rim from the skin alone (issue 26, align/base.hpp): the part frame's origin moves onto
  // it, and what lies below it (outliers under the rim, a fixture ring, a table) is not the part.
  begin("base");
  t0 = Clock::now();
  std::vector<Eigen::Vector3f> removed = cut_at_rim(r);  // what the base took away, final part frame
  for (const Eigen::Vector3f& p : r.outer_skin.below_points) removed.push_back((r.frame.scan_to_part * p.cast<double>()).cast<float>());
  r.outer_skin.below_points.clear();
  r.removal = check_removals(r.part, removed, r.outer_skin, job.safety.max_removed_fraction);
  ended({"base", r.part.size() + r.base.removed - r.base.restored, r.part.size(), since(t0)});

  // One surface model of the part for the segmentation's focus layering, the planner and the
  // verifier (plan/surface_model.hpp).
  begin("surface model");
  t0 = Clock::now();
  r.index = std::make_unique<NeighbourIndex>(r.part);
  SurfaceModelParams mp;
  mp.bridge_gap_mm = plan_params.bridge_gap_mm;
  r.model = std::make_unique<SurfaceModel>(r.part, *r.index, mp);
  {
    // What the outlier removal dropped but lies on the part is scanned surface all the same.
    std::vector<Eigen::Vector3f> dropped(r.pre.dropped.size());
    const Eigen::Isometry3f to_part = r.frame.scan_to_part.cast<float>();
    for (std::size_t i = 0; i < dropped.size(); ++i) dropped[i] = to_part * r.pre.dropped[i];
    r.support_points = r.model->add_support(dropped);
  }
  plan_params.model = r.model.get();
  const double model_s = since(t0);  // counted in the plan stage, as before the model fed the segmentation

  begin("segment");
  t0 = Clock::now();
  SegmentParams segp = segment_params(job);
  const Profile meridian = model_profile(*r.model);
  segp.meridian = &meridian;
  r.slices = segment(r.part, segp);
  ended({"segment", r.part.size(), r.slices.slices.size(), since(t0)});
  // The line's in-focus band (focus layering): where the part curves so that a line of h leaves the
  // depth of focus, its ends are fired out of focus or twice; a shorter line (the scanner set to it,
  // and segment.h_mm) spaces the rings the same and travels faster (same fluence). Advice only: the
  // scanner's line length is the cell's setting, not the program's.
  if (segp.layering == Layering::focus && !r.slices.layers.empty()) {
    double wa = 0, wb = 0;
    for (const Layer& L : r.slices.layers) {
      const double a = meridian.area_between(L.z_min, L.z_max);
      wa += a, wb += a * L.band_mm;
    }
    const double band = wa > 0 ? wb / wa : segp.h_mm;
    if (band < 0.9 * segp.h_mm) {
      r.suggested_line_mm = 5 * std::floor(band / 5);
      r.plan_advice.push_back(fmt::format(
          "line: on this part the {:.0f} mm galvo line stays in focus over {:.0f} mm on average (area-weighted): its ends are "
          "fired out of focus or twice; a {:.0f} mm line (the scanner set to it, and segment.h_mm={:.0f}) would cover it "
          "with less overlap at a higher rate (compare: cleanpath compare-layering SCAN --set segment.h_mm={:.0f})",
          segp.h_mm, band, r.suggested_line_mm, r.suggested_line_mm, r.suggested_line_mm));
    }
  }

  begin("plan");
  t0 = Clock::now();
  r.plan = plan_path(r.part, *r.index, r.slices, plan_params);
  ended({"plan", r.slices.slices.size(), r.plan.path.targets.size(), model_s + since(t0)});

  r.robot_setup = robot_setup(job, r.frame);
  r.part_to_robot = r.robot_setup.part_to_robot;
  if (job.robot.scan_to_robot || job.robot.placement) {
    begin("robot");
    t0 = Clock::now();
    const std::vector<Target> unsplit = r.plan.path.targets;  // the plan without regions, for the advice
    RegionsResult reg = plan_regions(r.plan.points, r.part, *r.index, r.slices, plan_params, r.robot_setup);
    r.plan = reg.plan;
    r.robot = std::move(reg);
    // Unreachable targets: which small move of the part would reach them (screened, issue 18).
    if (r.robot->reachable_fraction < 1.0) {
      r.placement_advice = advise_placement(unsplit, r.robot_setup, plan_params.approach_mm);
      r.plan_advice.push_back(r.placement_advice ? r.placement_advice->text
                                                 : std::string("placement: no move of the part by up to 600 mm closer or "
                                                               "farther and 400 mm up or down reaches every target; "
                                                               "`cleanpath place` searches the whole cell"));
    }
    ended({"robot", r.plan.path.targets.size(), r.robot->ranges.size(), since(t0)});
    if (!job.robot.scan_to_robot) {
      r.nominal_placement = job.robot.placement_source;
      r.plan.notes.push_back(not_calibrated_line(r.nominal_placement));
    }
  }

  // Every removal is a note (issue 26): what was taken away from the scan as not the part.
  if (r.outer_skin.applied) r.plan.notes.push_back(r.outer_skin.summary());
  if (r.base.removed > 0) r.plan.notes.push_back(r.base.summary());
  for (const std::string& a : r.plan_advice) r.plan.notes.push_back(a);
  if (r.robot && job.robot.turntable && job.turntable.coordinated)
    for (const char* d : {"krl", "urscript"})
      if (std::find(job.output.formats.begin(), job.output.formats.end(), d) != job.output.formats.end())
        r.plan.notes.push_back(fmt::format("output: no {} program: a coordinated turntable needs {} (turntable.mode "
                                           "indexed writes it)", d,
                                           std::string(d) == "krl" ? "the controller's external-kinematics base (EK)"
                                                                   : "an external axis URScript does not have"));

  begin("verify");
  t0 = Clock::now();
  const CoverageParams cp = coverage_params(job);
  // A path's verification: coverage and its per-layer (by height) and apex band (top 5 % of the
  // height) shares of the measured area, and the uncovered patches.
  const CoverageSamples coverage_on = coverage_samples(r.part, *r.model);  // the same for every verification
  struct Verification {
    CoverageResult coverage;
    std::vector<double> layer_coverage;
    double apex_coverage = 0;
    std::vector<UncoveredPatch> uncovered;
  };
  const auto verify_coverage = [&](const Path& path) {
    Verification v;
    v.coverage = simulate_coverage(r.part, *r.model, coverage_on, path, cp);
    const SurfaceSamples& ss = v.coverage.samples;
    const auto& layers = r.slices.layers;
    std::vector<double> n(layers.size(), 0.0), c(layers.size(), 0.0);
    const double top = r.model->top_z(), base = r.model->base_z();
    const double apex_from = top - 0.05 * (top - base);
    double an = 0, ac = 0;
    for (std::size_t i = 0; i < ss.positions.size(); ++i) {
      if (!ss.measured[i]) continue;
      const double z = ss.positions[i].z(), a = ss.area_mm2[i];
      const bool hit = v.coverage.sample_count[i] > 0;
      std::size_t l = 0;
      while (l + 1 < layers.size() && z >= layers[l].z_max) ++l;
      if (!layers.empty()) n[l] += a, c[l] += hit ? a : 0.0;
      if (z >= apex_from) an += a, ac += hit ? a : 0.0;
    }
    for (std::size_t l = 0; l < n.size(); ++l) v.layer_coverage.push_back(n[l] > 0 ? c[l] / n[l] : 0.0);
    v.apex_coverage = an > 0 ? ac / an : 0.0;
    v.uncovered = uncovered_patches(v.coverage);
    return v;
  };
  const auto keep = [&](Verification v) {
    r.coverage = std::move(v.coverage);
    r.layer_coverage = std::move(v.layer_coverage);
    r.apex_coverage = v.apex_coverage;
    r.uncovered = std::move(v.uncovered);
  };
  keep(verify_coverage(r.plan.path));
  r.coverage_before_touch_up = r.coverage.coverage_fraction;

  // The touch-up pass (issue 16): the uncovered patches above plan.touch_up_min_mm2 cleaned by short
  // arcs, appended to each region's path, then everything verified again. Up to
  // plan.touch_up_rounds rounds, each over the patches the last one left (an arc placed for a whole
  // patch misses the corners of one that is cut by a slanted scan border: a one-sided squat dome
  // ended one round at 99.35 %, under the gate, and three at 99.59 %). A round that does not raise
  // the coverage is dropped and ends the pass.
  r.touch_up_enabled = job.plan.touch_up;
  r.touch_up_min_mm2 = job.plan.touch_up_min_mm2;
  TouchUpResult skipped;
  for (int round = 0; job.plan.touch_up && round < job.plan.touch_up_rounds; ++round) {
    std::vector<TouchUpSpot> spots;
    for (const UncoveredPatch& u : r.uncovered) {
      if (u.area_mm2 < job.plan.touch_up_min_mm2) continue;
      constexpr double kDeg = 3.14159265358979323846 / 180;
      spots.push_back({u.azimuth_begin_deg * kDeg, u.azimuth_end_deg * kDeg, u.z_min_mm, u.z_max_mm, u.area_mm2});
    }
    if (spots.empty()) break;
    // The round on copies, kept only when it raises the coverage (else it ends the pass).
    const double before = r.coverage.coverage_fraction;
    const std::vector<AzimuthRange> ranges = r.robot ? r.robot->ranges : std::vector<AzimuthRange>{};
    Plan plan = r.plan;
    const TouchUpResult tu = add_touch_up(plan, spots, plan_params, meridian, segp, ranges);
    skipped = tu;  // the last round's bound (TouchUpResult::skipped_spots)
    std::optional<RegionsResult> robot = r.robot;
    if (robot) {
      robot->plan = plan;
      resolve_reach(*robot, r.robot_setup);
    }
    Verification v = verify_coverage(plan.path);
    if (!(v.coverage.coverage_fraction > before)) break;
    r.plan = std::move(plan);
    r.robot = std::move(robot);
    keep(std::move(v));
    r.touch_up.spots += tu.spots;
    r.touch_up.arcs += tu.arcs;
    r.touch_up.targets += tu.targets;
    r.touch_up.clean_length_mm += tu.clean_length_mm;
    r.touch_up_coverage.push_back(r.coverage.coverage_fraction);
    r.plan.notes.push_back(fmt::format(
        "touch-up round {}: {} patch{} of >= {:.0f} mm2 cleaned by {} arc{} ({:.2f} m laser-on): coverage {:.2f} -> {:.2f} %",
        round + 1, tu.spots, tu.spots == 1 ? "" : "es", job.plan.touch_up_min_mm2, tu.arcs, tu.arcs == 1 ? "" : "s",
        tu.clean_length_mm / 1000, 100 * before, 100 * r.coverage.coverage_fraction));
  }
  if (skipped.skipped_spots > 0) {
    r.touch_up.skipped_spots = skipped.skipped_spots;
    r.touch_up.skipped_area_mm2 = skipped.skipped_area_mm2;
    r.touch_up.skipped_length_mm = skipped.skipped_length_mm;
    r.plan.notes.push_back(fmt::format(
        "touch-up: {} patch{} ({:.1f} cm2) not touched up: their arcs would run {:.1f} m laser-on in over {:.0f} x the rings "
        "their height needs at the {:.0f} mm line (a flat top or a cap the rings cannot reach in focus?); left to the "
        "coverage gate",
        skipped.skipped_spots, skipped.skipped_spots == 1 ? "" : "es", skipped.skipped_area_mm2 / 100,
        skipped.skipped_length_mm / 1000, kTouchUpRingFactor, segp.h_mm));
  }
  // Escape moves (robot/regions.hpp): the cell's joint moves start and end well clear of the part.
  // The inserted targets are laser-off approach/retract points: the coverage does not change, the
  // per-target figures get the non-clean entries at their places.
  std::optional<std::vector<std::string>> move_failures;  // the chosen escapes' clearance, for the gate
  if (r.robot && job.robot.escape_mm > 0) {
    ClearEscapes esc = add_clear_escapes(r, job);
    move_failures = std::move(esc.move_failures);
    CoverageResult& c = r.coverage;
    for (const std::size_t at : esc.added) {
      const auto pos = static_cast<std::ptrdiff_t>(at);
      c.target_standoff_mm.insert(c.target_standoff_mm.begin() + pos, std::numeric_limits<double>::quiet_NaN());
      c.target_incidence_deg.insert(c.target_incidence_deg.begin() + pos, std::numeric_limits<double>::quiet_NaN());
      c.target_measured.insert(c.target_measured.begin() + pos, 1);
    }
  }
  {
    const SurfaceSamples& ss = r.coverage.samples;
    r.unscanned = unscanned_summary(ss);
    r.unscanned_policy = job.plan.unscanned;
    if (r.unscanned.area_m2 >= kReportedUnscannedM2) {
      const std::string what = job.plan.unscanned == UnscannedPolicy::skip      ? "NOT CLEANED (plan.unscanned = skip)"
                               : job.plan.unscanned == UnscannedPolicy::refuse ? "refused (plan.unscanned = refuse)"
                                                                                : "cleaned over the fitted surface of "
                                                                                  "revolution, NOT MEASURED (plan.unscanned = revolve)";
      r.plan.notes.push_back(fmt::format("unscanned: {}: {}", describe(r.unscanned), what));
    }
  }

  // Honest efficiency (issue 14): the area actually covered, over the cell's cycle: the robot's
  // cycle plus the moves outside the path (robot/regions.hpp cell_moves): from and to home, and
  // between regions the joint moves and the part's turn (the turntable's, or robot.turn_time_s).
  {
    PlanMetrics& m = r.plan.metrics;
    m.covered_area_m2 = r.coverage.covered_area_m2;
    m.region_change_s = m.home_move_s = 0;
    if (r.robot) {
      r.cell = cell_moves(*r.robot, r.robot_setup, job.robot.turn_time_s);
      m.region_change_s = r.cell.region_change_s;
      m.home_move_s = r.cell.home_s;
    }
    m.cell_cycle_time_s = m.cycle_time_s + m.region_change_s + m.home_move_s;
    m.efficiency_m2_per_h = m.cell_cycle_time_s > 0 ? m.covered_area_m2 / (m.cell_cycle_time_s / 3600) : 0.0;
    m.laser_on_rate_m2_per_h = m.clean_time_s > 0 ? m.covered_area_m2 / (m.clean_time_s / 3600) : 0.0;
    m.utilisation = m.cell_cycle_time_s > 0 ? m.clean_time_s / m.cell_cycle_time_s : 0.0;
    if (r.robot) r.robot->plan.metrics = m;
  }

  std::vector<TargetRobotCheck> rc;
  if (r.robot) {
    const RobotModel& model = robot_model(r.robot_setup.model);
    const auto& ts = r.plan.path.targets;
    // The joint step of each move, measured here from the joints the program will run (not taken
    // from the solver's bookkeeping): from the previous reachable target of the same region (each
    // region is its own routine, the part is turned in between).
    const TargetReach* prev = nullptr;
    int prev_region = -1;
    for (std::size_t i = 0; i < r.robot->reach.size(); ++i) {
      const TargetReach& t = r.robot->reach[i];
      TargetRobotCheck c{t.reachable, !t.reachable || within_limits(model, t.joints)};
      c.laser_on = i < ts.size() && ts[i].laser;
      const int region = i < ts.size() ? ts[i].region : 0;
      if (t.reachable) {
        if (prev && region == prev_region) {
          for (int j = 0; j < 6; ++j) {
            const double d = std::abs(t.joints[j] - prev->joints[j]) * 180 / 3.14159265358979323846;
            if (d > c.step_deg) c.step_deg = d, c.step_joint = j;
          }
        }
        prev = &t;
        prev_region = region;
      }
      rc.push_back(c);
    }
  }
  SafetyParams sp = safety_params(job);
  sp.allow_unmeasured = job.plan.unscanned == UnscannedPolicy::revolve;
  r.safety = check_plan(r.part, *r.index, r.plan.path, r.coverage.target_standoff_mm, r.coverage.target_incidence_deg, rc,
                        r.part_to_robot, sp, r.model.get(), &r.coverage.target_measured);
  // The joint moves outside the path (home, region changes) must clear the part too (issue 18).
  if (r.robot) {
    const HeadBody head{job.plan.focal_mm, job.tool.head_length_mm, job.tool.head_radius_mm};
    // Computed for the escapes already (nothing since changes the joint moves), else here.
    for (std::string& f : move_failures ? std::move(*move_failures)
                                        : joint_move_clearance(*r.robot, r.robot_setup, *r.model, head, job.safety.clearance_mm))
      r.safety.plan_failures.push_back(std::move(f));
  }
  // Never a PASS for part of the part (issue 26): removals that took the part itself.
  if (r.removal.part_removed_points > 0) {
    const double per_point = r.part.empty() ? 0 : r.coverage.model_area_m2 * 1e6 / static_cast<double>(r.part.size());
    const std::string line = r.removal.describe(per_point, job.safety.max_removed_fraction);
    r.plan.notes.push_back(line);
    if (r.removal.refused) r.safety.plan_failures.push_back(line);
  }
  // The coverage gate (issue 16): every patch cleaned once, or the plan is refused with the patches named.
  if (r.coverage.measured_area_m2 > 0 && r.coverage.coverage_fraction < job.safety.min_coverage) {
    // (The patches hold every uncovered measured sample: their area is the uncovered share.)
    const double uncovered_cm2 = (1 - r.coverage.coverage_fraction) * r.coverage.measured_area_m2 * 1e4;
    r.safety.plan_failures.push_back(fmt::format(
        "coverage {:.2f} % of the measured surface is below safety.min_coverage {:.2f} %: {:.1f} cm2 uncovered in {} patch{} "
        "(the largest {})",
        100 * r.coverage.coverage_fraction, 100 * job.safety.min_coverage, uncovered_cm2, r.uncovered.size(),
        r.uncovered.size() == 1 ? "" : "es", r.uncovered.empty() ? std::string("none") : describe(r.uncovered.front())));
    // The report lists the plan's notes: the largest patches, where an operator looks for them.
    for (const std::string& line : describe_largest(r.uncovered, kListedPatches)) r.plan.notes.push_back("uncovered: " + line);
  }
  ended({"verify", r.plan.path.targets.size(), r.safety.violations.size(), since(t0)});
  return r;
}

std::string describe(const UnscannedSummary& u) {
  const double end = std::fmod(u.azimuth_end_deg, 360.0);
  return fmt::format("{:.3f} m2 the scan did not measure (azimuth {:.0f}..{:.0f} deg{}, height {:.0f}..{:.0f} mm)", u.area_m2,
                     u.azimuth_begin_deg, end, u.azimuth_end_deg > 360 ? " through 0" : "", u.z_min_mm, u.z_max_mm);
}

UnscannedSummary unscanned_summary(const SurfaceSamples& ss) {
  UnscannedSummary u;
  std::vector<char> bin(360, 0);
  double zmin = 1e300, zmax = -1e300, area = 0;
  for (std::size_t i = 0; i < ss.positions.size(); ++i) {
    if (ss.measured[i]) continue;
    const Eigen::Vector3f& p = ss.positions[i];
    area += ss.area_mm2[i];
    zmin = std::min(zmin, double(p.z())), zmax = std::max(zmax, double(p.z()));
    double a = std::atan2(double(p.y()), double(p.x())) * 180 / 3.14159265358979323846;
    if (a < 0) a += 360;
    bin[static_cast<std::size_t>(std::min(359.0, std::floor(a)))] = 1;
  }
  if (area <= 0) return u;
  u.area_m2 = area * 1e-6;
  u.z_min_mm = zmin, u.z_max_mm = zmax;
  std::tie(u.azimuth_begin_deg, u.azimuth_end_deg) = azimuth_range(bin);
  return u;
}

std::string describe_cell(const JobResult& r) {
  if (!r.robot) return {};
  const TurntableSetup& t = r.robot_setup.turntable;
  const std::size_t n = r.robot->ranges.size();
  std::string who;
  if (t.enabled && t.coordinated)
    who = fmt::format("turntable {} coordinated: the table turns the part with each ring, one pass", t.unit);
  else if (t.enabled)
    who = fmt::format("turntable {} indexed: the table turns the part to {} angle{} between regions", t.unit, n, n == 1 ? "" : "s");
  else if (n > 1)
    who = fmt::format("the operator turns the part to {} absolute angles (mark at 0 deg), the robot at home meanwhile", n);
  else
    who = "one region, no turn";
  const PlanMetrics& m = r.plan.metrics;
  return fmt::format("{}; {} home move{} ({:.0f} s), {:.0f} s between regions", who, r.cell.home_moves,
                     r.cell.home_moves == 1 ? "" : "s", m.home_move_s, m.region_change_s);
}

RobotSetup robot_setup(const JobConfig& job, const Frame& frame) {
  RobotSetup s;
  s.model = job.robot.model;
  if (job.robot.scan_to_robot) s.part_to_robot = *job.robot.scan_to_robot * frame.scan_to_part.inverse();
  else if (job.robot.placement) s.part_to_robot = *job.robot.placement;  // nominal (scan_to_robot = it * scan_to_part)
  const ToolData t = tool_data(job);
  s.flange_to_tcp = Eigen::Isometry3d::Identity();
  s.flange_to_tcp.translation() = t.tcp_mm;
  s.flange_to_tcp.linear() = t.tcp_orientation.toRotationMatrix();
  s.reach.max_joint_step_deg = job.robot.max_joint_step_deg;
  s.reach.roll_step_deg = job.robot.roll_step_deg;
  s.reach.roll_range_deg = job.robot.roll_step_deg > 0 ? 180 : 0;
  s.regions = job.robot.regions;
  s.max_regions = job.robot.max_regions;
  s.home_deg = job.robot.home_deg;
  TurntableSetup& tt = s.turntable;
  tt.enabled = job.robot.turntable;
  tt.coordinated = job.turntable.coordinated;
  tt.unit = job.turntable.unit;
  tt.min_deg = job.turntable.min_deg, tt.max_deg = job.turntable.max_deg;
  tt.speed_deg_s = job.turntable.speed_deg_s;
  if (job.turntable.axis) {
    // A frame on the given axis: z up the axis, x the part frame's x made perpendicular to it (any
    // x would do: only rotations about z are used).
    const auto& a = *job.turntable.axis;
    const Eigen::Vector3d z = Eigen::Vector3d(a[3], a[4], a[5]).normalized();
    Eigen::Vector3d x = s.part_to_robot.linear().col(0);
    x -= x.dot(z) * z;
    if (x.norm() < 1e-6) x = z.unitOrthogonal();
    x.normalize();
    Eigen::Isometry3d f = Eigen::Isometry3d::Identity();
    f.linear().col(0) = x, f.linear().col(1) = z.cross(x), f.linear().col(2) = z;
    f.translation() = Eigen::Vector3d(a[0], a[1], a[2]);
    tt.base_to_table = f;
  }
  return s;
}

ToolData tool_data(const JobConfig& job) {
  ToolData t;
  if (job.tool.tcp) {  // a measured 6-DOF TCP (tool.tcp)
    const auto& v = *job.tool.tcp;
    t.tcp_mm = Eigen::Vector3d(v[0], v[1], v[2]);
    t.tcp_orientation = Eigen::Quaterniond(v[3], v[4], v[5], v[6]).normalized();
  } else {
    t.tcp_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(job.tool.mount_tilt_deg * 3.14159265358979323846 / 180,
                                                             Eigen::Vector3d::UnitY()));
    t.tcp_mm = job.tool.tcp_mm ? *job.tool.tcp_mm
                               : Eigen::Vector3d(t.tcp_orientation * Eigen::Vector3d(0, 0, job.tool.head_length_mm + job.plan.focal_mm));
  }
  t.mass_kg = job.tool.mass_kg;
  t.cog_mm = Eigen::Vector3d(0, 0, 0.5 * job.tool.head_length_mm);
  return t;
}

Profile model_profile(const SurfaceModel& model) {
  // Heights every 0.25 mm from the base plane to the model's top; closed on the axis at the top.
  Profile p;
  const double z0 = model.base_z(), z1 = model.top_z();
  const int n = std::max(2, static_cast<int>(std::ceil((z1 - z0) / 0.25)));
  for (int i = 0; i <= n; ++i) {
    const double z = i == n ? z1 : z0 + (z1 - z0) * i / n;
    const double r = model.radius_at(z);
    if (!std::isfinite(r)) continue;
    p.z.push_back(z);
    p.r.push_back(r);
  }
  if (p.z.empty()) fail("segment: the surface model has no meridian");
  // The model ends where its data ends (a few mm off the axis at a pointed tip): the last
  // segment continued to the axis, as the measured profile closes at the apex (no flat top).
  if (p.r.back() > 0) {
    const std::size_t k = p.z.size() - 1;
    double zt = p.z[k] + p.r[k];  // 45 degrees without a usable last segment
    if (k > 0 && p.r[k - 1] > p.r[k] + 1e-9) zt = p.z[k] + p.r[k] * (p.z[k] - p.z[k - 1]) / (p.r[k - 1] - p.r[k]);
    p.z.push_back(std::max(zt, p.z[k]));
    p.r.push_back(0.0);
  }
  p.s.assign(p.z.size(), 0.0);
  for (std::size_t i = 1; i < p.z.size(); ++i) p.s[i] = p.s[i - 1] + std::hypot(p.z[i] - p.z[i - 1], p.r[i] - p.r[i - 1]);
  p.bin_mm = 0.25;
  return p;
}

SegmentParams segment_params(const JobConfig& job) {
  SegmentParams p = job.segment;
  p.focal_depth_mm = job.plan.process.laser.focal_depth_mm;
  p.max_incidence_rad = job.plan.process.laser.max_incidence_rad;
  return p;
}

CoverageParams coverage_params(const JobConfig& job) {
  const PlanParams pp = effective_plan_params(job);
  CoverageParams cp;
  cp.mode = pp.process.mode;
  cp.line_mm = pp.process.line_mm;
  cp.field_w_mm = pp.process.field_w_mm;
  cp.focal_depth_mm = pp.process.laser.focal_depth_mm;
  cp.max_incidence_rad = pp.process.laser.max_incidence_rad;
  cp.focal_mm = pp.focal_mm;
  return cp;
}

SafetyParams safety_params(const JobConfig& job) {
  SafetyParams p;
  p.standoff_tol_mm = job.safety.standoff_tol_mm;
  p.max_incidence_rad = job.safety.max_incidence_deg * 3.14159265358979323846 / 180;
  p.head_radius_mm = job.tool.head_radius_mm;
  p.head_length_mm = job.tool.head_length_mm;
  p.clearance_mm = job.safety.clearance_mm;
  p.max_joint_step_deg = job.robot.max_joint_step_deg;
  if (job.safety.workspace) {
    const auto& w = *job.safety.workspace;
    p.workspace = WorkspaceBox{Eigen::Vector3d(w[0], w[1], w[2]), Eigen::Vector3d(w[3], w[4], w[5])};
  }
  return p;
}

}  // namespace cleanpath
