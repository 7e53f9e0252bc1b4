#pragma once
// The job report (paper section 3, and past it): one self-contained report.html that opens offline
// from file:// — the viewer (three.js, bundled at build time from viewer/ and compiled into
// cleanpath) and all data embedded, no request made. It shows:
//  - the 3D view: the surface cloud coloured by slice, by coverage count or by standoff error
//    (switchable, with a legend), the trajectory coloured by kind (clean / transition / approach /
//    retract), the tool axis at every target, layers / regions / kinds toggled, and a click on a
//    target shows its index, kind, layer, region, pose (robot and part frame), speed and joints;
//  - the unfolded slice map (paper Fig. 8b) from the per-point unfolded coordinates, with the
//    uncovered points marked on request;
//  - the metrics (points per stage, layers, slices, targets, coverage, standoff / incidence errors,
//    reachability, cycle time, m²/h against the paper's 2.94) and the job parameters.
//
// Inputs: the plan (plan.json as written by the planner; unknown keys ignored, optional blocks such
// as robot, coverage, joints may be missing) and the surface cloud, which plan.json does not hold.
// The planner writes the cloud beside plan.json as surface.ply (write_report_cloud) so that
// `cleanpath report PLAN.json` can rebuild the report later.
//
// Targets are drawn through `position_part` (falling back to `position` when absent) with the tool
// axis `tool_axis_part`; the move into target i takes target i's kind, except that the leg from an
// approach or transition pose down to the first cleaning target counts as approach / transition.
//
// Limits: the browser gets at most ReportOptions::max_points points (a deterministic subsample,
// subsample()); in the page, positions and unfolded coordinates are quantised to 16 bits over their
// range (0.02 mm for a 1.2 m part, 0.006 deg), standoff errors to 0.01 mm within +-327.67 mm,
// coverage counts clamp at 255 (about 20 bytes a point: the 90 000 points of the budget make 1.8 MB
// of the page); the page carries the targets as columns of float32 numbers (7 significant digits:
// 0.0001 mm at 2 m, where the viewer shows at most 4 decimals), 16/32-bit integers, keys of few
// values (kind, speed, layer, table angle) as 8-bit codes, a target without a key still without it
// (viewer/src/data.js has the layout): about 125 bytes a target with robot poses and joints, the
// demo's 10 k targets 1.25 MB; plan.json keeps every digit. The viewer needs WebGL.

#include <nlohmann/json.hpp>

#include <Eigen/Core>

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"
#include "cleanpath/segment/segment.hpp"

namespace cleanpath::report {

/// The surface cloud a report shows, in the PART frame (mm). `points` is required; every other
/// array is empty (not known) or has one entry per point.
struct ReportCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<int> slice;           ///< slice id (plan.json layers[].slices[].id), -1 = none
  std::vector<int> coverage;        ///< cleaning passes whose footprint covers the point (>= 0)
  std::vector<float> standoff_mm;   ///< signed focus error: beam distance to the point minus L
  std::vector<Eigen::Vector2f> unfolded;  ///< (azimuth deg in [0, 360), meridian arc from the base, mm)

  std::size_t size() const { return points.size(); }
  /// Throws Error (naming `what`) when an array has neither 0 nor size() entries.
  void check(const std::string& what) const;
};

/// The unfolded coordinates of paper Fig. 8b for a segmented part cloud, exactly as
/// segment/slices_io.hpp's unfolded.png places points: u = azimuth about the part axis in degrees
/// [0, 360), v = meridian arc length from the base (layer slant lengths, linear in z within a layer).
/// Throws Error when `slices` does not belong to `part_cloud`.
std::vector<Eigen::Vector2f> unfolded_coords(const PointCloud& part_cloud, const Slices& slices);

/// The report cloud of a segmented part cloud: points, slice ids, unfolded coordinates (coverage
/// and standoff left empty for the caller to fill from verify/).
ReportCloud make_report_cloud(const PointCloud& part_cloud, const Slices& slices);

/// At most `max_points` points of `cloud`: the ones with the smallest splitmix64(index) hashes, in
/// their original order (deterministic, spatially unbiased, independent of thread count). The
/// whole cloud when it is no larger.
ReportCloud subsample(const ReportCloud& cloud, std::size_t max_points);

struct ReportOptions {
  std::size_t max_points = 90000;  ///< cap on the points sent to the browser (~1.8 MB of the page)
  std::string title;                ///< page title; empty = "cleanpath report"
  bool write_cloud = true;          ///< write_report: also surface.ply (the planner: output.surface_ply)
};

/// Checks that `plan` is a plan.json object the report can show: `targets` an array whose entries
/// each carry a position_part (or position) of 3 finite numbers; `layers`, `metrics`, `stages`,
/// `job` of the right JSON type when present. Throws Error naming `file` and the key otherwise.
void check_plan(const nlohmann::json& plan, const std::filesystem::path& file = "plan.json");

/// The plan.json schema this version writes (job/plan_json.cpp) and reads: check_plan refuses a
/// plan of another `schema_version` or `format` (a newer schema may mean something else by a key).
inline constexpr int kPlanSchemaVersion = 1;

/// The report page (UTF-8 HTML text). Throws Error for a bad plan or cloud (check_plan, check).
std::string report_html(const nlohmann::json& plan, const ReportCloud& cloud, const ReportOptions& options = {});
/// Writes report_html() to `out` atomically.
void write_report_html(const std::filesystem::path& out, const nlohmann::json& plan, const ReportCloud& cloud,
                       const ReportOptions& options = {});

/// The file name the planner writes beside plan.json and `cleanpath report` reads.
inline constexpr const char* kReportCloudFile = "surface.ply";

/// Writes the cloud as a binary little-endian PLY (opens in CloudCompare, MeshLab): element vertex
/// with float x y z, then only the arrays present: int slice, int coverage, float standoff_mm,
/// float u, float v. Atomic.
void write_report_cloud(const std::filesystem::path& path, const ReportCloud& cloud);
/// Reads a PLY with float/double x y z and the optional properties above (any scalar type).
/// Throws Error naming the file when it is not such a PLY or is truncated.
ReportCloud read_report_cloud(const std::filesystem::path& path);

/// Reads plan.json; throws Error naming the file (and the byte) when it is not JSON or fails check_plan.
nlohmann::json read_plan(const std::filesystem::path& path);

struct ReportFiles {
  std::filesystem::path html, preview, cloud;
};
/// The planner's one call after writing plan.json: beside `plan_path` writes surface.ply (the whole
/// cloud; only with options.write_cloud, else files.cloud is empty), report.html and preview.png
/// (report/preview.hpp). Returns the paths written.
ReportFiles write_report(const std::filesystem::path& plan_path, const nlohmann::json& plan,
                         const ReportCloud& cloud, const ReportOptions& options = {});

}  // namespace cleanpath::report
