// cleanpath convert IN OUT: change a scan's format (and units, encoding).
#include <fmt/format.h>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct ConvertArgs {
  std::string input, output;
  ReadCli read;
  std::string out_format;
  std::string encoding = "binary";
  std::string out_units = "mm";
};

Encoding parse_encoding(const std::string& s) {
  if (s == "ascii") return Encoding::ascii;
  if (s == "binary" || s == "binary_little_endian") return Encoding::binary;
  if (s == "binary_big_endian") return Encoding::binary_big_endian;
  if (s == "binary_compressed") return Encoding::binary_compressed;
  fail("unknown --encoding '" + s + "' (expected ascii, binary, binary_big_endian, binary_compressed)");
}

int run_convert(const ConvertArgs& a) {
  ReadReport rep;
  ReadOptions ro = to_read_options(a.read);
  WriteOptions wo;
  if (!a.out_format.empty()) wo.format = parse_format(a.out_format);
  wo.encoding = parse_encoding(a.encoding);
  wo.units = parse_units(a.out_units);
  const Format of = wo.format ? *wo.format : format_from_extension(a.output);
  // A mesh stays a mesh when the output can hold faces (PLY, STL, OBJ); otherwise it is sampled.
  ro.keep_mesh = of == Format::ply || of == Format::stl || of == Format::obj;
  check_output_is_not_input(a.output, {{a.input, "scan"}});
  const PointCloud cloud = read_cloud(a.input, ro, &rep);
  if ((of == Format::stl || of == Format::obj) && !cloud.is_mesh())
    fail(a.input, "is a point cloud without faces; it cannot be written as " + format_name(of));
  write_cloud(a.output, cloud, wo);
  out(fmt::format("{} -> {}: {} points{}\n", a.input, a.output, cloud.size(),
                  cloud.is_mesh() ? fmt::format(", {} faces", cloud.faces.size()) : std::string()));
  return kExitOk;
}

const Register reg{{"convert", "Convert a scan between formats (ply, pcd, xyz, stl, obj)",
                    [](CLI::App& app) {
                      auto a = std::make_shared<ConvertArgs>();
                      app.add_option("IN", a->input, "Input scan")->required();
                      app.add_option("OUT", a->output, "Output file; format from its extension")->required();
                      add_read_options(app, a->read);
                      app.add_option("--out-format", a->out_format, "Output format, overriding the extension");
                      app.add_option("--encoding", a->encoding,
                                     "ascii | binary | binary_big_endian (PLY, STL: binary) | binary_compressed (PCD)");
                      app.add_option("--out-units", a->out_units, "Unit written to the output: mm|m|in");
                      return RunFn([a] { return run_convert(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
