// cleanpath info SCAN [--json]: what is in a scan file.
#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/preprocess/neighbours.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct InfoArgs {
  std::string input;
  bool json = false;
  ReadCli read;
};

int run_info(const InfoArgs& a) {
  ReadReport rep;
  ReadOptions ro = to_read_options(a.read);
  ro.keep_mesh = true;  // report the file as it is
  const PointCloud cloud = read_cloud(a.input, ro, &rep);
  const Aabb box = bounding_box(cloud);
  const double spacing = median_nn_spacing(cloud);
  const Eigen::Vector3f ext = box.extent();
  if (a.json) {
    nlohmann::ordered_json j;
    j["file"] = a.input;
    j["format"] = rep.format;
    j["fields"] = rep.fields;
    j["points_in_file"] = rep.points_in_file;
    j["non_finite_dropped"] = rep.non_finite_dropped;
    j["points"] = cloud.size();
    j["faces"] = cloud.faces.size();
    if (rep.height > 1) j["organized"] = {{"width", rep.width}, {"height", rep.height}};
    j["units"] = "mm";
    j["bbox"] = {{"min", {box.min.x(), box.min.y(), box.min.z()}},
                 {"max", {box.max.x(), box.max.y(), box.max.z()}}};
    j["extent"] = {ext.x(), ext.y(), ext.z()};
    j["median_nn_spacing"] = spacing;
    out(j.dump(2) + "\n");
    return kExitOk;
  }
  std::string s;
  s += fmt::format("file            {}\n", a.input);
  s += fmt::format("format          {}\n", rep.format);
  s += fmt::format("fields          {}\n", fmt::join(rep.fields, " "));
  s += fmt::format("points read     {} of {} in file ({} non-finite dropped)\n", cloud.size(),
                   rep.points_in_file, rep.non_finite_dropped);
  if (cloud.is_mesh()) s += fmt::format("faces           {}\n", cloud.faces.size());
  if (rep.height > 1) s += fmt::format("organized       {} x {}\n", rep.width, rep.height);
  if (box.valid) {
    s += fmt::format("bbox min (mm)   {:.3f} {:.3f} {:.3f}\n", box.min.x(), box.min.y(), box.min.z());
    s += fmt::format("bbox max (mm)   {:.3f} {:.3f} {:.3f}\n", box.max.x(), box.max.y(), box.max.z());
    s += fmt::format("extent (mm)     {:.3f} x {:.3f} x {:.3f}\n", ext.x(), ext.y(), ext.z());
    s += fmt::format("median spacing  {:.4g} mm (nearest neighbour)\n", spacing);
  }
  out(s);
  return kExitOk;
}

const Register reg{{"info", "Describe a scan: points, NaN dropped, fields, bounding box, spacing",
                    [](CLI::App& app) {
                      auto a = std::make_shared<InfoArgs>();
                      app.add_option("SCAN", a->input, "Scan file (ply, pcd, xyz/csv/pts, stl, obj)")
                          ->required();
                      app.add_flag("--json", a->json, "Print JSON instead of text");
                      add_read_options(app, a->read);
                      return RunFn([a] { return run_info(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
