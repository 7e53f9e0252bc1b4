// cleanpath filter IN OUT: preprocessing of paper 2.1.2 (voxel grid, statistical outlier removal).
#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/preprocess/preprocess.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct FilterArgs {
  std::string input, output;
  std::optional<double> voxel;
  std::string voxel_xyz;
  int sor_k = 50;
  double sor_std = 1.0;
  bool no_sor = false;
  bool json = false;
  ReadCli read;
};

/// The leaf from --voxel / --voxel-xyz: every component > 0, or all 0 (voxel grid off).
Eigen::Vector3d parse_leaf(const FilterArgs& a) {
  if (a.voxel && !a.voxel_xyz.empty()) fail("--voxel and --voxel-xyz: give one of them, not both");
  Eigen::Vector3d leaf = VoxelGridParams{}.leaf_mm;
  std::string what;
  if (a.voxel) {
    leaf.setConstant(*a.voxel);
    what = "--voxel " + fmt::format("{}", *a.voxel);
  } else if (!a.voxel_xyz.empty()) {
    what = "--voxel-xyz " + a.voxel_xyz;
    std::size_t pos = 0;
    for (int d = 0; d < 3; ++d) {
      const std::size_t comma = a.voxel_xyz.find(',', pos);
      if ((d < 2) != (comma != std::string::npos)) fail(what + ": expected three numbers X,Y,Z (mm)");
      const std::string part = a.voxel_xyz.substr(pos, d < 2 ? comma - pos : std::string::npos);
      std::size_t used = 0;
      try {
        leaf[d] = std::stod(part, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (part.empty() || used != part.size()) fail(what + ": '" + part + "' is not a number");
      pos = comma + 1;
    }
  }
  const bool all_zero = leaf.x() == 0 && leaf.y() == 0 && leaf.z() == 0;
  for (int d = 0; d < 3; ++d)
    if (!all_zero && !(std::isfinite(leaf[d]) && leaf[d] > 0))
      fail(what + ": every leaf size must be a finite number > 0 mm (0 switches the voxel grid off)");
  return leaf;
}

int run_filter(const FilterArgs& a) {
  using Clock = std::chrono::steady_clock;
  PreprocessParams p;
  p.voxel.leaf_mm = parse_leaf(a);
  p.sor.enabled = !a.no_sor;
  p.sor.k = a.sor_k;
  p.sor.std_mul = a.sor_std;
  if (p.sor.enabled && p.sor.k < 1) fail("--sor-k: must be >= 1, got " + std::to_string(p.sor.k));
  if (p.sor.enabled && !(std::isfinite(p.sor.std_mul) && p.sor.std_mul >= 0))
    fail("--sor-std: must be a finite number >= 0, got " + fmt::format("{}", p.sor.std_mul));
  validate(p);
  format_from_extension(a.output);  // refuse an unknown output format before any work
  check_output_is_not_input(a.output, {{a.input, "scan"}});

  const auto t0 = Clock::now();
  ReadReport rep;
  PointCloud cloud = read_cloud(a.input, to_read_options(a.read), &rep);
  const double read_s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (cloud.empty()) fail(a.input, "the scan has no points");
  const PreprocessResult res = naming_file(a.input, [&] { return preprocess(cloud, p); });
  const std::size_t points_read = cloud.size();
  cloud = PointCloud{};  // release the input before writing (peak memory)
  const auto t1 = Clock::now();
  write_cloud(a.output, res.cloud);
  const double write_s = std::chrono::duration<double>(Clock::now() - t1).count();

  if (a.json) {
    nlohmann::ordered_json j;
    j["input"] = a.input;
    j["output"] = a.output;
    j["points_read"] = points_read;
    j["read_seconds"] = read_s;
    j["stages"] = nlohmann::ordered_json::array();
    for (const StageStats& s : res.stages)
      j["stages"].push_back({{"name", s.name},
                             {"points_in", s.points_in},
                             {"points_out", s.points_out},
                             {"removed", s.points_in - s.points_out},
                             {"seconds", s.seconds}});
    j["points_written"] = res.cloud.size();
    j["write_seconds"] = write_s;
    out(j.dump(2) + "\n");
    return kExitOk;
  }
  std::string s;
  s += fmt::format("{:<16} {:>10} points  {:8.3f} s  ({})\n", "read", points_read, read_s, a.input);
  for (const StageStats& st : res.stages)
    s += fmt::format("{:<16} {:>10} -> {:>10} points ({} removed)  {:8.3f} s\n", st.name,
                     st.points_in, st.points_out, st.points_in - st.points_out, st.seconds);
  s += fmt::format("{:<16} {:>10} points  {:8.3f} s  ({})\n", "write", res.cloud.size(), write_s,
                   a.output);
  out(s);
  return kExitOk;
}

const Register reg{{"filter",
                    "Preprocess a scan (paper 2.1.2): voxel-grid downsampling, statistical outlier removal",
                    [](CLI::App& app) {
                      auto a = std::make_shared<FilterArgs>();
                      app.add_option("IN", a->input, "Scan file (ply, pcd, xyz/csv/pts, stl, obj)")->required();
                      app.add_option("OUT", a->output, "Output cloud (format from the extension)")->required();
                      app.add_option("--voxel", a->voxel, "Voxel leaf size (mm, all axes; 0 = no voxel grid; default 3)");
                      app.add_option("--voxel-xyz", a->voxel_xyz, "Voxel leaf size per axis X,Y,Z (mm)");
                      app.add_option("--sor-k", a->sor_k, "Outlier removal: neighbours per point (paper: 50)");
                      app.add_option("--sor-std", a->sor_std, "Outlier removal: remove mean distance > mu + S*sigma (paper: 1)");
                      app.add_flag("--no-sor", a->no_sor, "Skip statistical outlier removal");
                      app.add_flag("--json", a->json, "Print the stage report as JSON");
                      add_read_options(app, a->read);
                      return RunFn([a] { return run_filter(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
