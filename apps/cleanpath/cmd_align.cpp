// cleanpath align IN OUT [--axis ...] [--azimuth-ref x,y,z] [--report align.json]: find the part
// frame of a scan (paper 2.1.3) and write the scan in that frame, plus the frame as JSON.
#include <fmt/format.h>

#include "cleanpath/align/align.hpp"
#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct AlignArgs {
  std::string input, output;
  std::string axis = "auto";
  std::string azimuth_ref;
  std::string report;
  ReadCli read;
};

int run_align(const AlignArgs& a) {
  AlignParams params = parse_axis_spec(a.axis);
  if (!a.azimuth_ref.empty()) params.azimuth_ref = parse_direction(a.azimuth_ref, "--azimuth-ref");
  check_output_is_not_input(a.output, {{a.input, "scan"}});
  if (!a.report.empty()) check_output_is_not_input(a.report, {{a.input, "scan"}});
  const PointCloud cloud = read_cloud(a.input, to_read_options(a.read));
  Frame frame;
  try {
    frame = align(cloud, params);
  } catch (const Error& e) {
    if (!e.file().empty()) throw;
    throw Error(a.input, e.message(), e.location());  // name the scan the geometry came from
  }
  const PointCloud part = to_part_frame(cloud, frame);
  // Both outputs are built before either is written; each write is atomic.
  const std::string json = frame_to_json(frame);
  write_cloud(a.output, part);
  if (!a.report.empty()) write_file_atomic(a.report, json);
  const Eigen::Vector3d& ax = frame.axis_scan;
  const Eigen::Vector3d& o = frame.origin_scan;
  out(fmt::format("{} -> {}: {} points\n"
                  "method   {}\n"
                  "axis     {:.6f} {:.6f} {:.6f} (scan frame, base -> apex)\n"
                  "origin   {:.3f} {:.3f} {:.3f} mm (scan frame, on the axis at the base)\n"
                  "height   {:.3f} mm\n"
                  "fit RMS  {:.4f} mm (distance to the fitted surface of revolution)\n",
                  a.input, a.output, part.size(), frame.method, ax.x(), ax.y(), ax.z(), o.x(), o.y(), o.z(),
                  frame.height_mm, frame.fit_rms_mm));
  return kExitOk;
}

const Register reg{{"align", "Find the part frame (symmetry axis, base, azimuth zero) and write the aligned scan",
                    [](CLI::App& app) {
                      auto a = std::make_shared<AlignArgs>();
                      app.add_option("IN", a->input, "Scan file (filtered; ply, pcd, xyz/csv/pts, stl, obj)")->required();
                      app.add_option("OUT", a->output, "Aligned scan; format from its extension")->required();
                      app.add_option("--axis", a->axis,
                                     "auto (fit a surface of revolution; default), paper (PCA, eqs. 5-11), "
                                     "x, y, z or \"ax,ay,az\" (a known axis, base -> apex; its position is fitted)")
                          ->capture_default_str();
                      app.add_option("--azimuth-ref", a->azimuth_ref,
                                     "\"x,y,z\": direction in the scan frame that defines azimuth zero (default scan X)");
                      app.add_option("--report", a->report, "Write the frame as JSON (e.g. align.json)");
                      add_read_options(app, a->read);
                      return RunFn([a] { return run_align(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
