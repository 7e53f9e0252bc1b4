// Format dispatch, unit conversion, the metres warning and the float precision check. The readers
// and writers themselves live in io_ply.cpp, io_pcd.cpp, io_text.cpp and io_mesh.cpp.
#include "cleanpath/cloud/io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/log.hpp"

namespace cleanpath {
namespace fs = std::filesystem;

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// Positions are float32 (cloud/point_cloud.hpp), whose spacing at x is about x * 2^-23: 0.0156 mm
// from 131 m, 1 mm from 8.4 km. A scan in site or georeferenced coordinates has lost that much by
// the time it is read, and every stage after would work on the quantised points. Re-centring on
// read (a double offset added back at every output) would need every stage and writer to carry
// the offset; instead the loss is stated: a warning past 0.01 mm, and a refusal past 0.5 mm (half
// the ~1 mm standoff tolerance the plan is checked against).
constexpr double kWarnSpacingMm = 0.01;
constexpr double kRefuseSpacingMm = 0.5;

void check_float_precision(const fs::path& path, const Aabb& box) {
  if (!box.valid) return;
  const float m = std::max(box.min.cwiseAbs().maxCoeff(), box.max.cwiseAbs().maxCoeff());
  const double spacing =
      static_cast<double>(std::nextafter(m, std::numeric_limits<float>::infinity())) - static_cast<double>(m);
  if (spacing > kRefuseSpacingMm)
    fail(path, fmt::format("coordinates up to {:.6g} mm: float precision {:.3g} mm; move the origin near the "
                           "part (positions are 32-bit floats; the plan needs better than {} mm)",
                           m, spacing, kRefuseSpacingMm));
  if (spacing > kWarnSpacingMm)
    log::warn("{}: coordinates up to {:.6g} mm: float precision {:.3g} mm (positions are 32-bit floats); "
              "move the origin near the part for full precision",
              path.string(), m, spacing);
}
}  // namespace

Format parse_format(const std::string& name) {
  const std::string n = lower(name);
  if (n == "ply") return Format::ply;
  if (n == "pcd") return Format::pcd;
  if (n == "xyz" || n == "txt" || n == "csv" || n == "pts" || n == "text") return Format::text;
  if (n == "stl") return Format::stl;
  if (n == "obj") return Format::obj;
  fail("unknown format '" + name + "' (expected ply, pcd, xyz, csv, pts, stl or obj)");
}

std::string format_name(Format f) {
  switch (f) {
    case Format::ply: return "ply";
    case Format::pcd: return "pcd";
    case Format::text: return "xyz";
    case Format::stl: return "stl";
    case Format::obj: return "obj";
  }
  return "?";
}

Format format_from_extension(const fs::path& path) {
  std::string ext = lower(path.extension().string());
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  if (ext.empty()) fail(path, "no file extension; give the format with --format");
  try {
    return parse_format(ext);
  } catch (const Error&) {
    fail(path, "unknown file extension '." + ext +
                   "' (expected .ply, .pcd, .xyz, .csv, .pts, .txt, .stl or .obj; or give --format)");
  }
}

Units parse_units(const std::string& name) {
  const std::string n = lower(name);
  if (n == "mm") return Units::mm;
  if (n == "m") return Units::m;
  if (n == "in" || n == "inch") return Units::in;
  fail("unknown units '" + name + "' (expected mm, m or in)");
}

double units_to_mm(Units u) {
  switch (u) {
    case Units::mm: return 1.0;
    case Units::m: return 1000.0;
    case Units::in: return 25.4;
  }
  return 1.0;
}

PointCloud read_cloud(const fs::path& path, const ReadOptions& options, ReadReport* report) {
  ReadReport local;
  ReadReport& rep = report ? *report : local;
  rep = ReadReport{};
  const Format format = options.format ? *options.format : format_from_extension(path);
  PointCloud cloud;
  switch (format) {
    case Format::ply: cloud = read_ply(path, &rep, options.max_points); break;
    case Format::pcd: cloud = read_pcd(path, &rep, options.max_points); break;
    case Format::text: cloud = read_text(path, options.text, &rep, options.max_points); break;
    case Format::stl: cloud = read_stl(path, &rep, options.max_points); break;
    case Format::obj: cloud = read_obj(path, &rep, options.max_points); break;
  }

  // Units first, so mesh sampling densities (per mm²) mean what they say.
  const Aabb box = bounding_box(cloud);
  if (options.units) {
    const double f = units_to_mm(*options.units);
    if (f != 1.0) scale(cloud, static_cast<float>(f));
  } else if (box.valid && box.extent().maxCoeff() < 10.0f) {
    log::warn("{}: extent is only {:.3g} units; it looks like metres. Give --units m (or --units mm "
              "to silence this)", path.string(), box.extent().maxCoeff());
  }
  // Every reader's output passes here, in mm (a mesh before sampling: samples lie within it).
  const bool scaled = options.units && units_to_mm(*options.units) != 1.0;
  check_float_precision(path, scaled ? bounding_box(cloud) : box);

  if (cloud.is_mesh() && !options.keep_mesh) {
    try {
      MeshSampleParams sp = options.sample;
      sp.max_points = std::min(sp.max_points, options.max_points);
      cloud = sample_mesh(cloud, sp);
    } catch (const Error& e) {
      if (!e.file().empty()) throw;
      fail(path, e.message());  // name the mesh file the problem is in
    }
    rep.sampled_from_mesh = true;
  }
  return cloud;
}

void write_cloud(const fs::path& path, const PointCloud& cloud, const WriteOptions& options) {
  const Format format = options.format ? *options.format : format_from_extension(path);
  const double f = 1.0 / units_to_mm(options.units);
  const PointCloud* out = &cloud;
  PointCloud scaled;
  if (f != 1.0) {
    scaled = cloud;
    scale(scaled, static_cast<float>(f));
    out = &scaled;
  }
  switch (format) {
    case Format::ply: write_ply(path, *out, options.encoding); break;
    case Format::pcd: write_pcd(path, *out, options.encoding); break;
    case Format::text: write_text(path, *out); break;
    case Format::stl: write_stl(path, *out, options.encoding); break;
    case Format::obj: write_obj(path, *out); break;
  }
}

}  // namespace cleanpath
