#pragma once
// A realistic job for the report tests, with honest geometry: the scanner simulator's tangent ogive
// (cloud/synth.hpp, part frame = shape frame: +z the axis, base at z = 0), segmented by the real
// segmenter (segment/segment.hpp), one cleaning target per slice — aim point u the closest surface
// point to the slice centroid, tool point Q = u + L n on the TRUE normal (paper eq. 18), tool z = -n,
// tool x along the ring — rings per layer from the base up, a lifted transition between layers, an
// approach before and a retract after. plan.json follows the issue-5 schema (no robot block, no
// joints: the report must cope). Per point:
//  - coverage: clean targets whose h x w footprint (a square in the tangent plane at u, within
//    30 mm of it along n) contains the point;
//  - standoff error: (Q - p) . n - L for the target of the point's slice (the defocus the point sees,
//    non-zero because the patch is curved);
//  - unfolded: report::unfolded_coords.
// The job block carries a "</script>" string to prove the page escapes it.

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/report/html.hpp"
#include "cleanpath/segment/segment.hpp"

namespace cleanpath::test {

struct ReportFixture {
  nlohmann::json plan;
  report::ReportCloud cloud;
  RadomeShape shape;
  double focal_mm = 0;
  std::vector<Eigen::Vector3d> aim;  ///< per target: the surface point the laser focuses on
};

inline nlohmann::json json3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

inline ReportFixture make_report_fixture(std::size_t points = 30000, double focal_mm = 250.0) {
  constexpr double kPi = 3.14159265358979323846;
  ReportFixture F;
  F.focal_mm = focal_mm;
  SynthParams sp;
  sp.points = points;
  sp.seed = 11;
  const SynthResult synth = synth_radome(sp);
  F.shape = sp.shape;
  const PointCloud& part = synth.cloud;  // identity pose: the file frame is the part frame
  SegmentParams seg;
  seg.pixel_mm = 1.0;
  const Slices slices = segment(part, seg);
  F.cloud = report::make_report_cloud(part, slices);

  const double L = focal_mm;
  const Eigen::Isometry3d part_to_robot =
      Eigen::Translation3d(1800, -200, 400) * Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ());
  struct Pose {
    Eigen::Vector3d u, n, Q;
    Eigen::Matrix3d R;  // columns: tool x, y, z in the part frame
  };
  std::vector<Pose> slice_pose(slices.slices.size());
  for (const Slice& s : slices.slices) {
    Pose P;
    P.u = F.shape.closest_point(s.centroid);
    P.n = F.shape.normal_at(P.u);
    P.Q = P.u + L * P.n;
    const Eigen::Vector3d z = -P.n;
    Eigen::Vector3d x(-P.u.y(), P.u.x(), 0);  // azimuthal direction: the ring's direction of travel
    if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitY();
    x = (x - x.dot(z) * z).normalized();
    P.R.col(0) = x;
    P.R.col(1) = z.cross(x);
    P.R.col(2) = z;
    slice_pose[static_cast<std::size_t>(s.id)] = P;
  }

  nlohmann::json targets = nlohmann::json::array();
  std::vector<int> target_slice;
  auto add = [&](const Eigen::Vector3d& Q, const Eigen::Matrix3d& R, const char* kind, int layer, double speed,
                 bool laser, int slice) {
    const Eigen::Vector3d focus = Q + L * R.col(2);
    const Eigen::Quaterniond q_robot(part_to_robot.rotation() * R);
    nlohmann::json t;
    t["position"] = json3(part_to_robot * focus);
    t["quaternion"] = {q_robot.w(), q_robot.x(), q_robot.y(), q_robot.z()};
    t["position_part"] = json3(Q);
    t["tool_axis_part"] = json3(R.col(2));
    t["layer"] = layer;
    t["kind"] = kind;
    t["speed_mm_s"] = speed;
    t["laser"] = laser;
    t["region"] = 0;
    targets.push_back(t);
    F.aim.push_back(focus);
    target_slice.push_back(slice);
  };
  const int G = static_cast<int>(slices.layers.size());
  int prev_last = -1;
  for (int k = 0; k < G; ++k) {
    std::vector<int> ring;
    for (const Slice& s : slices.slices)
      if (s.layer == k) ring.push_back(s.id);
    if (ring.empty()) continue;
    const Pose& first = slice_pose[static_cast<std::size_t>(ring.front())];
    if (prev_last < 0) {
      add(first.Q + 150 * first.n, first.R, "approach", k, 250, false, -1);
    } else {
      const Pose& a = slice_pose[static_cast<std::size_t>(prev_last)];
      const Eigen::Vector3d n = (a.n + first.n).normalized();
      add(0.5 * (a.Q + first.Q) + 60 * n, first.R, "transition", k - 1, 150, false, -1);
    }
    for (const int id : ring) {
      const Pose& P = slice_pose[static_cast<std::size_t>(id)];
      add(P.Q, P.R, "clean", k, 40, true, id);
    }
    prev_last = ring.back();
  }
  const Pose& last = slice_pose[static_cast<std::size_t>(prev_last)];
  add(last.Q + 150 * last.n, last.R, "retract", G - 1, 250, false, -1);

  // Per-point coverage, standoff error and incidence.
  const std::size_t n = F.cloud.size();
  std::vector<int> slice_target(slices.slices.size(), -1);
  for (std::size_t j = 0; j < target_slice.size(); ++j)
    if (target_slice[j] >= 0) slice_target[static_cast<std::size_t>(target_slice[j])] = static_cast<int>(j);
  F.cloud.coverage.assign(n, 0);
  F.cloud.standoff_mm.assign(n, 0.0f);
  double e_max = 0, e_sq = 0, inc_max = 0, inc_sum = 0;
  std::size_t covered = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = F.cloud.points[i].cast<double>();
    for (std::size_t j = 0; j < target_slice.size(); ++j) {
      if (target_slice[j] < 0) continue;
      const Pose& P = slice_pose[static_cast<std::size_t>(target_slice[j])];
      const Eigen::Vector3d d = p - P.u;
      if (std::abs(d.dot(P.R.col(0))) <= seg.w_mm / 2 && std::abs(d.dot(P.R.col(1))) <= seg.h_mm / 2 &&
          std::abs(d.dot(P.n)) <= 30.0)
        F.cloud.coverage[i]++;
    }
    covered += F.cloud.coverage[i] > 0;
    const int t = slice_target[static_cast<std::size_t>(F.cloud.slice[i])];
    const Pose& P = slice_pose[static_cast<std::size_t>(target_slice[static_cast<std::size_t>(t)])];
    const double e = (P.Q - p).dot(P.n) - L;
    F.cloud.standoff_mm[i] = static_cast<float>(e);
    e_max = std::max(e_max, std::abs(e));
    e_sq += e * e;
    const double inc =
        std::acos(std::clamp(P.n.dot(F.shape.normal_at(F.shape.closest_point(p))), -1.0, 1.0)) * 180 / kPi;
    inc_max = std::max(inc_max, inc);
    inc_sum += inc;
  }

  // Cycle time: every move at the speed of the target it ends at.
  double t_all = 0, t_clean = 0;
  for (std::size_t j = 1; j < targets.size(); ++j) {
    Eigen::Vector3d a, b;
    for (int c = 0; c < 3; ++c) {
      a[c] = targets[j - 1]["position_part"][c].get<double>();
      b[c] = targets[j]["position_part"][c].get<double>();
    }
    const double dt = (b - a).norm() / targets[j]["speed_mm_s"].get<double>();
    t_all += dt;
    if (targets[j]["kind"] == "clean") t_clean += dt;
  }

  nlohmann::json layers = nlohmann::json::array();
  for (const Layer& Ly : slices.layers) {
    nlohmann::json sl = nlohmann::json::array();
    for (const Slice& s : slices.slices)
      if (s.layer == Ly.index)
        sl.push_back({{"id", s.id}, {"points", s.points.size()}, {"centroid", json3(s.centroid)},
                      {"normal", json3(slice_pose[static_cast<std::size_t>(s.id)].n)}});
    layers.push_back({{"index", Ly.index}, {"z_min", Ly.z_min}, {"z_max", Ly.z_max}, {"sectors", Ly.sectors},
                      {"slices", sl}});
  }
  auto flat = [](const Eigen::Matrix4d& M) {
    nlohmann::json a = nlohmann::json::array();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) a.push_back(M(r, c));
    return a;
  };
  const double area_m2 = F.shape.area_mm2() / 1e6;
  nlohmann::json& plan = F.plan;
  plan["units"] = "mm";
  plan["frames"] = {{"scan_to_part", flat(Eigen::Matrix4d::Identity())}, {"part_to_robot", flat(part_to_robot.matrix())}};
  plan["axis"] = {{"origin", {0, 0, 0}}, {"direction", {0, 0, 1}}};
  plan["layers"] = layers;
  plan["targets"] = targets;
  plan["metrics"] = {{"surface_area_m2", area_m2},
                     {"cycle_time_s", t_all},
                     {"efficiency_m2_per_h", area_m2 / (t_all / 3600)},
                     {"utilisation", t_clean / t_all},
                     {"coverage_fraction", double(covered) / double(n)},
                     {"standoff_error_mm", {{"max", e_max}, {"rms", std::sqrt(e_sq / double(n))}}},
                     {"incidence_deg", {{"max", inc_max}, {"mean", inc_sum / double(n)}}}};
  plan["stages"] = {{{"name", "synth"}, {"points_in", 0}, {"points_out", part.size()}},
                    {{"name", "segment"}, {"points_in", part.size()}, {"points_out", part.size()}}};
  // The verdict block of a plan that passed the safety gate (docs/plan-schema.md).
  plan["verdict"] = "pass";
  plan["programs"] = {"rapid", "krl"};
  plan["safety"] = {{"ok", true}, {"summary", fmt::format("all {} targets pass", targets.size())},
                    {"violations", nlohmann::json::array()}};
  plan["notes"] = {"fixture: one target per slice"};
  plan["job"] = {{"segment", {{"h_mm", seg.h_mm}, {"w_mm", seg.w_mm}, {"layering", "adaptive"}}},
                 {"tool", {{"focal_mm", L}}},
                 {"note", "fixture </script><script>window.__injected = 1</script> & <b>bold</b>"}};
  return F;
}

}  // namespace cleanpath::test
