// cleanpath synth radome -o OUT [...]: a synthetic radome scan with its ground truth beside it
// (OUT without extension + ".truth.json").
#include <fmt/format.h>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct SynthArgs {
  std::string what;
  std::string output;
  std::string shape = "ogive";
  std::string encoding = "binary";
  SynthParams p;
};

Encoding parse_synth_encoding(const std::string& s) {
  if (s == "ascii") return Encoding::ascii;
  if (s == "binary" || s == "binary_little_endian") return Encoding::binary;
  if (s == "binary_big_endian") return Encoding::binary_big_endian;
  if (s == "binary_compressed") return Encoding::binary_compressed;
  fail("unknown --encoding '" + s + "' (expected ascii, binary, binary_big_endian, binary_compressed)");
}

std::filesystem::path truth_path(const std::filesystem::path& out) {
  std::filesystem::path t = out;
  t.replace_extension(".truth.json");
  return t;
}

int run_synth(SynthArgs a) {
  if (a.what != "radome") fail("synth: unknown target '" + a.what + "' (available: radome)");
  a.p.shape.kind = parse_shape(a.shape);
  WriteOptions wo;
  wo.encoding = parse_synth_encoding(a.encoding);
  const std::filesystem::path out_path = a.output;
  format_from_extension(out_path);  // a bad extension fails before any work
  const SynthResult r = synth_radome(a.p);
  const std::string truth = truth_to_json(r.truth, a.p);
  const std::filesystem::path tp = truth_path(out_path);
  write_cloud(out_path, r.cloud, wo);
  write_file_atomic(tp, truth);
  const std::string hollow =
      a.p.inner_wall_mm > 0 ? fmt::format(", {} inner skin, {} rim face (wall {} mm)", r.truth.inner_points,
                                          r.truth.rim_points, a.p.inner_wall_mm)
                            : std::string();
  out(fmt::format("{}: {} L {} D {}{}: {} points ({} surface{}, {} outliers, {} stand; {} occluded, {} in holes); truth {}\n",
                  out_path.string(), shape_name(r.truth.shape.kind), r.truth.shape.length_mm, r.truth.shape.diameter_mm,
                  a.p.flip ? " apex down" : "", r.cloud.size(), r.truth.surface_points, hollow, r.truth.outlier_points,
                  r.truth.stand_points, r.truth.occluded_removed, r.truth.hole_removed, tp.string()));
  return kExitOk;
}

const Register reg{{"synth", "Simulate a radome scan with known ground truth (synth radome -o scan.ply)",
                    [](CLI::App& app) {
                      auto a = std::make_shared<SynthArgs>();
                      app.add_option("WHAT", a->what, "What to simulate: radome")->required();
                      app.add_option("-o,--output", a->output, "Output scan; format from its extension")->required();
                      app.add_option("--shape", a->shape, "ogive | von-karman | ellipsoid | paraboloid | blunted-cone");
                      app.add_option("--length", a->p.shape.length_mm, "Length base to apex (mm)");
                      app.add_option("--diameter", a->p.shape.diameter_mm, "Base diameter (mm)");
                      app.add_option("--nose-radius", a->p.shape.nose_radius_mm,
                                     "Blunted cone nose radius (mm; 0 = 0.15 * diameter)");
                      app.add_option("--points", a->p.points, "Surface points before defects (area-uniform)");
                      app.add_option("--views", a->p.views,
                                     "Scanner stations around the part (0 = whole surface; 1 = a one-sided scan)");
                      app.add_option("--noise", a->p.noise_mm, "Gaussian noise sigma along the normal (mm)");
                      app.add_option("--outliers", a->p.outliers, "Outliers as a fraction of --points, in [0, 1)");
                      app.add_option("--holes", a->p.holes, "Missing discs");
                      app.add_option("--hole-radius", a->p.hole_radius_mm, "Radius of each missing disc (mm)");
                      app.add_flag("--stand", a->p.stand, "Add a base stand (plate + legs) under the rim");
                      app.add_option("--stand-fraction", a->p.stand_fraction,
                                     "Stand points as a fraction of --points (0.05; 0.3 is about the part's density)");
                      app.add_option("--fixture", a->p.fixture_mm,
                                     "Stand the part on a mounting ring this tall (mm; radius 1.04 R) on a table "
                                     "(to 1.6 R), at the part's point density (0 = none)");
                      app.add_option("--inner", a->p.inner_wall_mm,
                                     "Hollow shell: scan the inner skin (the shape offset inward by WALL_MM) and the rim "
                                     "face too (0 = outer skin only)");
                      app.add_flag("--flip", a->p.flip, "The part lies apex down (180 deg about x before --pose)");
                      app.add_option("--pose", a->p.pose, "identity | random | \"rx,ry,rz,tx,ty,tz\" (degrees, mm)");
                      app.add_option("--seed", a->p.seed, "Random seed");
                      app.add_option("--encoding", a->encoding,
                                     "ascii | binary | binary_big_endian (PLY) | binary_compressed (PCD)");
                      return RunFn([a] { return run_synth(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
