// cleanpath: from a raw radome scan to a laser-cleaning robot program. This file only parses the
// global flags, dispatches to the subcommand and turns errors into one line and exit code 2.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <new>
#include <string>
#include <vector>
#include <unistd.h>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/log.hpp"
#include "cleanpath/core/parallel.hpp"
#include "command.hpp"

namespace cleanpath::cli {

GlobalOptions& globals() {
  static GlobalOptions g;
  return g;
}

std::vector<CommandSpec>& registry() {
  static std::vector<CommandSpec> r;
  return r;
}

void out(const std::string& text) {
  if (!globals().quiet) std::fwrite(text.data(), 1, text.size(), stdout);
}

void add_read_options(CLI::App& app, ReadCli& r) {
  app.add_option("--format", r.format, "Input format, overriding the extension: ply|pcd|xyz|csv|pts|stl|obj");
  app.add_option("--units", r.units, "Unit of the input coordinates: mm|m|in (default mm, with a warning when the extent looks like metres)");
  app.add_option("--columns", r.columns, "Text input: column meaning, e.g. x,y,z,r,g,b,i (nx,ny,nz normals, _ skip)");
  app.add_option("--sample-density", r.sample_density, "Mesh input: sample this many points per mm² (default 1 when neither sampling option is given)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--sample-points", r.sample_points, "Mesh input: sample this many points in total");
  app.add_option("--sample-seed", r.seed, "Mesh input: random seed of the sampling");
}

ReadOptions to_read_options(const ReadCli& r) {
  ReadOptions o;
  if (!r.format.empty()) o.format = parse_format(r.format);
  if (!r.units.empty()) o.units = parse_units(r.units);
  if (!r.columns.empty()) {
    std::string col;
    for (char c : r.columns + ",") {
      if (c == ',') {
        if (col.empty()) fail("--columns: empty column name in '" + r.columns + "'");
        o.text.columns.push_back(col);
        col.clear();
      } else {
        col += c;
      }
    }
  }
  o.sample.density_per_mm2 = r.sample_density;
  o.sample.points = r.sample_points;
  o.sample.seed = r.seed;
  o.max_points = globals().max_points;
  return o;
}

void add_job_options(CLI::App& app, JobCli& j) {
  app.add_option("-c,--config", j.file, "Job file (YAML); every key has a default (cleanpath job --print-default)");
  app.add_option("--set", j.sets, "Override one job key, e.g. --set segment.h_mm=80 (repeatable)")
      ->take_all()->allow_extra_args(false);
}

void add_axis_option(CLI::App& app, JobCli& j) {
  app.add_option("--axis", j.axis,
                 "The part's symmetry axis (job key align.axis): auto (fit a surface of revolution; the default), paper "
                 "(PCA, eqs. 5-11), x, y, z or \"ax,ay,az\" (a known axis, base -> apex)");
}

JobConfig load_job(const JobCli& j) {
  JobConfig job = j.file.empty() ? JobConfig{} : cleanpath::load_job(j.file);
  if (!j.axis.empty()) {
    try {
      apply_override(job, "align.axis=" + j.axis);
    } catch (const Error& e) {
      throw Error("--axis", e.message());
    }
  }
  for (const auto& s : j.sets) apply_override(job, s);
  return job;
}

}  // namespace cleanpath::cli

namespace {
/// The one error line: the message, with the warnings held back during the run folded in (a units
/// warning explains many errors), every part printable() (no newline can split it).
int print_error(const std::string& message) {
  std::string line = "cleanpath: error: " + cleanpath::printable(message);
  const std::vector<std::string> warnings = cleanpath::log::take_warnings();
  for (std::size_t i = 0; i < warnings.size(); ++i)
    line += (i == 0 ? " (after warning: " : "; ") + cleanpath::printable(warnings[i]);
  if (!warnings.empty()) line += ")";
  line += "\n";
  std::fwrite(line.data(), 1, line.size(), stderr);
  return cleanpath::cli::kExitError;
}

extern "C" void on_signal(int sig) {
  // An output set being swapped into place finishes first (microseconds) and raises it again.
  if (cleanpath::defer_termination_signal(sig)) return;
  cleanpath::remove_pending_temp_files();
  const char msg[] = "cleanpath: interrupted; no output was left half-written\n";
  [[maybe_unused]] auto w = ::write(STDERR_FILENO, msg, sizeof msg - 1);
  std::_Exit(128 + sig);
}
}  // namespace

int main(int argc, char** argv) {
  using namespace cleanpath;
  using namespace cleanpath::cli;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  CLI::App app{"cleanpath " CLEANPATH_VERSION
               ": shape-following laser-cleaning trajectories and robot programs from a raw radome scan"};
  app.name("cleanpath");
  app.set_version_flag("--version", std::string(CLEANPATH_VERSION));
  app.option_defaults()->always_capture_default();
  app.require_subcommand(1, 1);
  app.fallthrough();
  GlobalOptions& g = globals();
  app.add_option("--threads", g.threads, "Worker threads (0 = all cores, at most 1024); output is identical for any count")
      ->check(CLI::Range(0, 1024));
  app.add_option("--max-points", g.max_points,
                 "Refuse an input with more points than this (header counts are checked before reading)")
      ->check(CLI::PositiveNumber);
  app.add_flag("-q,--quiet", g.quiet, "Print nothing but errors");
  app.add_flag("-v,--verbose", g.verbose, "Print stage details");

  auto& specs = registry();
  std::sort(specs.begin(), specs.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::map<CLI::App*, RunFn> runs;
  for (const auto& spec : specs) {
    CLI::App* sub = app.add_subcommand(spec.name, spec.summary);
    sub->option_defaults()->always_capture_default();
    runs[sub] = spec.setup(*sub);
  }

  // Name an unknown command plainly (CLI11 would only say that a subcommand is required).
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--threads" || arg == "--max-points") {
      ++i;
      continue;
    }
    if (arg.empty() || arg[0] == '-') continue;
    if (std::none_of(specs.begin(), specs.end(), [&](const auto& c) { return c.name == arg; })) {
      std::string names;
      for (const auto& c : specs) names += (names.empty() ? "" : ", ") + c.name;
      return print_error("unknown command '" + arg + "' (commands: " + names + ")");
    }
    break;
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return print_error(std::string(e.what()) + " (see cleanpath --help)");
  }

  log::set_level(g.quiet ? log::Level::quiet : g.verbose ? log::Level::verbose : log::Level::normal);
  // Warnings wait for the end of the command: printed when it succeeds, folded into the error line
  // when it fails (stderr then holds exactly one line).
  log::defer_warnings(true);
  note_mapped_inputs(true);  // what this command reads, none of its outputs may replace
  try {
    set_thread_count(g.threads);
    for (const auto& [sub, run] : runs)
      if (sub->parsed()) {
        const int code = run();
        log::flush_warnings();
        return code;
      }
    return kExitError;
  } catch (const Error& e) {
    return print_error(e.what());
  } catch (const std::bad_alloc&) {
    return print_error("out of memory: the input is too large for this machine (see --max-points)");
  } catch (const std::exception& e) {
    return print_error(std::string("internal error: ") + e.what());
  }
}
