// cleanpath report PLAN.json [-o report.html]: rebuild the job report from plan.json and the
// surface cloud the planner wrote beside it (surface.ply, report/html.hpp).
#include <fmt/format.h>

#include <filesystem>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/log.hpp"
#include "cleanpath/report/html.hpp"
#include "cleanpath/report/preview.hpp"
#include "command.hpp"

namespace cleanpath::cli {
namespace {

struct ReportArgs {
  std::string plan;
  std::string output;
  std::string cloud;
  std::string preview;
  bool no_preview = false;
  std::size_t max_points = report::ReportOptions{}.max_points;
  std::string title;
};

int run_report(const ReportArgs& a) {
  namespace fs = std::filesystem;
  const fs::path plan_path = a.plan;
  {
    const fs::path dir0 = plan_path.parent_path();
    const std::vector<InputFile> inputs = {{plan_path, "plan"},
                                           {a.cloud.empty() ? dir0 / report::kReportCloudFile : fs::path(a.cloud), "surface cloud"}};
    const fs::path html0 = a.output.empty() ? dir0 / "report.html" : fs::path(a.output);
    check_output_is_not_input(html0, inputs);
    if (!a.no_preview) check_output_is_not_input(a.preview.empty() ? html0.parent_path() / "preview.png" : fs::path(a.preview), inputs);
  }
  const nlohmann::json plan = report::read_plan(plan_path);
  const fs::path dir = plan_path.parent_path();
  const fs::path cloud_path = a.cloud.empty() ? dir / report::kReportCloudFile : fs::path(a.cloud);
  report::ReportCloud cloud;
  if (fs::exists(cloud_path))
    cloud = report::read_report_cloud(cloud_path);
  else if (!a.cloud.empty())
    fail(cloud_path, "no such file");
  else
    log::warn("{}: not found, the report shows the path without the surface", cloud_path.string());
  const fs::path html = a.output.empty() ? dir / "report.html" : fs::path(a.output);
  report::ReportOptions ro;
  ro.max_points = a.max_points;
  ro.title = a.title.empty() ? fmt::format("cleanpath report: {}", plan_path.filename().string()) : a.title;
  report::write_report_html(html, plan, cloud, ro);
  std::string msg = fmt::format("wrote {} ({} targets, {} of {} surface points)\n", html.string(),
                                plan["targets"].size(), std::min(cloud.size(), ro.max_points), cloud.size());
  if (!a.no_preview) {
    const fs::path png = a.preview.empty() ? html.parent_path() / "preview.png" : fs::path(a.preview);
    report::write_preview_png(png, plan, cloud);
    msg += fmt::format("wrote {}\n", png.string());
  }
  out(msg);
  return kExitOk;
}

const Register reg{{"report", "Write report.html (3D viewer, unfolded map, metrics) and preview.png from plan.json",
                    [](CLI::App& app) {
                      auto a = std::make_shared<ReportArgs>();
                      app.add_option("PLAN", a->plan, "plan.json written by the planner")->required();
                      app.add_option("-o,--output", a->output, "Report file (default: report.html beside PLAN)");
                      app.add_option("--cloud", a->cloud,
                                     "Surface cloud PLY (default: surface.ply beside PLAN; without it the "
                                     "report shows the path only)");
                      app.add_option("--preview", a->preview, "Preview image (default: preview.png beside the report)");
                      app.add_flag("--no-preview", a->no_preview, "Do not write the preview image");
                      app.add_option("--max-points", a->max_points, "Most surface points sent to the browser")
                          ->check(CLI::Range(std::size_t{1}, std::size_t{50000000}));
                      app.add_option("--title", a->title, "Page title");
                      return RunFn([a] { return run_report(*a); });
                    }}};

}  // namespace
}  // namespace cleanpath::cli
