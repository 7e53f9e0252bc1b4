// cleanpath segment IN OUTDIR: align a scan and cut it into the slice database (paper 2.1.3, 2.2),
// writing slices.ply, slices.csv, unfolded.png and align.json into OUTDIR.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "cleanpath/align/align.hpp"
#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/job/config.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/segment/segment.hpp"
#include "cleanpath/segment/slices_io.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct SegmentArgs {
  std::string input, outdir;
  JobCli job;
  bool assume_aligned = false;
  ReadCli read;
};

int run_segment(const SegmentArgs& a) {
  using Clock = std::chrono::steady_clock;
  // Parameters first: a bad value stops before any reading or writing.
  const JobConfig job = load_job(a.job);
  validate(job.segment);
  // The folder's four outputs are one set (core/file.hpp OutputSet) that joins what DIR holds;
  // locked and checked first.
  const std::filesystem::path dir(a.outdir);
  std::vector<InputFile> inputs = job_inputs(a.job, job);
  inputs.push_back({a.input, "scan"});
  const OutputFolder folder(dir, {"slices.ply", "slices.csv", "unfolded.png", "align.json"}, inputs);

  const auto t0 = Clock::now();
  const PointCloud scan = read_cloud(a.input, to_read_options(a.read));
  if (scan.empty()) fail(a.input, "the scan has no points to segment");
  Frame frame;
  PointCloud part;
  if (a.assume_aligned) {
    frame.method = "assumed";  // --assume-aligned: the scan is already in the part frame
    const Aabb box = bounding_box(scan);
    frame.height_mm = box.extent().z();
    part = scan;
  } else {
    frame = naming_file(a.input, [&] { return align(scan, job.align); });
    part = to_part_frame(scan, frame);
  }
  const auto t1 = Clock::now();
  const Slices slices = naming_file(a.input, [&] { return segment(part, segment_params(job)); });
  const auto t2 = Clock::now();

  // Everything is produced in memory first, so a failure leaves OUTDIR as it was.
  const std::vector<std::uint8_t> png = unfolded_png(part, slices);
  const std::string csv = slices_csv(slices);
  const std::string json = frame_to_json(frame);
  OutputSet set(dir, /*keep_previous=*/true);  // a plan's or demo's outputs in DIR stay
  write_slices_ply(set.path("slices.ply"), part, slices);
  set.write("slices.csv", csv);
  set.write("unfolded.png", std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
  set.write("align.json", json);
  set.commit();
  const auto t3 = Clock::now();

  auto sec = [](auto d) { return std::chrono::duration<double>(d).count(); };
  std::string s;
  s += fmt::format("{:<10} {} points, frame '{}' ({:.3f} s)\n", "aligned", part.size(), frame.method,
                   sec(t1 - t0));
  s += fmt::format("{:<10} {} layers ({}), {} slices ({:.3f} s)\n", "segmented", slices.layers.size(),
                   layering_name(job.segment.layering), slices.slices.size(), sec(t2 - t1));
  for (const Layer& L : slices.layers)
    s +=
        fmt::format("  layer {:>3}  z {:8.1f} .. {:8.1f} mm  slant {:6.1f} mm  W {:7.1f} mm  {:>3} sectors\n",
                    L.index, L.z_min, L.z_max, L.slant_mm, L.circumference_mm, L.sectors);
  for (const std::string& note : slices.merged_notes) s += "  note: " + note + "\n";
  s += fmt::format("{:<10} {}/slices.ply, slices.csv, unfolded.png, align.json ({:.3f} s)\n", "wrote",
                   a.outdir, sec(t3 - t2));
  out(s);
  return kExitOk;
}

const Register reg{
    {"segment",
     "Align a scan and cut it into slices (paper 2.2): slices.ply, slices.csv, unfolded.png, align.json",
     [](CLI::App& app) {
       auto a = std::make_shared<SegmentArgs>();
       app.add_option("IN", a->input, "Scan file (ply, pcd, xyz/csv/pts, stl, obj), preprocessed")
           ->required();
       app.add_option("OUTDIR", a->outdir, "Folder for slices.ply, slices.csv, unfolded.png, align.json")
           ->required();
       add_job_options(app, a->job);
       add_axis_option(app, a->job);
       app.add_flag("--assume-aligned", a->assume_aligned,
                    "The scan is already in the part frame (+z the axis, base at z = 0): skip alignment");
       add_read_options(app, a->read);
       return RunFn([a] { return run_segment(*a); });
     }}};

}  // namespace
}  // namespace cleanpath::cli
