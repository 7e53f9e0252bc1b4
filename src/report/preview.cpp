// preview.png: three orthographic views of cloud + path (see report/preview.hpp).
#include "cleanpath/report/preview.hpp"

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/png.hpp"
#include "cleanpath/segment/slices_io.hpp"
#include "segment/opencv.hpp"

namespace cleanpath::report {
namespace {

constexpr int kTitlePx = 30, kLegendPx = 30, kMarginPx = 10, kPadPx = 14;

Eigen::Vector3d target_point(const nlohmann::json& t) {
  // The laser head's path (paper eq. 18) when given, else the TCP (focal point), else the robot frame.
  const auto& p = t.contains("tool_point_part") ? t["tool_point_part"]
                  : t.contains("position_part") ? t["position_part"]
                                                : t["position"];
  return {p[0].get<double>(), p[1].get<double>(), p[2].get<double>()};
}

// BGR of a target kind: the same colours as viewer/src/colors.js KIND_COLORS.
cv::Scalar kind_bgr(const std::string& kind) {
  if (kind == "transition") return {0, 140, 255};
  if (kind == "approach") return {184, 162, 23};
  if (kind == "retract") return {108, 51, 214};
  return {26, 26, 26};
}

// The kind of the move from target a to b: b's kind, except that the leg from an approach or
// transition pose down to the first cleaning target belongs to that approach or transition (the
// same rule as viewer/src/main.js).
std::string move_kind(const nlohmann::json& a, const nlohmann::json& b) {
  const std::string ka = a.value("kind", std::string("clean")), kb = b.value("kind", std::string("clean"));
  return kb == "clean" && (ka == "approach" || ka == "transition") ? ka : kb;
}

// Depth along each view's line of sight, larger = nearer the viewer: front looks along +y (from
// -y), side along -x (from +x), top along -z (from +z).
double nearness(int v, const Eigen::Vector3d& p) { return v == 0 ? -p.y() : v == 1 ? p.x() : p.z(); }

}  // namespace

Eigen::Vector2d PreviewLayout::pixel(int v, const Eigen::Vector3d& p) const {
  const double cx = kMarginPx + v * (view_px + kMarginPx) + view_px / 2.0;
  const double cy = title_px + view_px / 2.0;
  const Eigen::Vector3d d = p - centre;
  switch (v) {
    case 0: return {cx + d.x() * mm_to_px, cy - d.z() * mm_to_px};
    case 1: return {cx + d.y() * mm_to_px, cy - d.z() * mm_to_px};
    default: return {cx + d.x() * mm_to_px, cy - d.y() * mm_to_px};
  }
}

PreviewLayout preview_layout(const nlohmann::json& plan, const ReportCloud& cloud, const PreviewOptions& options) {
  check_plan(plan);
  cloud.check("report cloud");
  Eigen::AlignedBox3d box;
  for (const auto& p : cloud.points) box.extend(p.cast<double>());
  for (const auto& t : plan["targets"]) box.extend(target_point(t));
  PreviewLayout L;
  L.view_px = std::clamp(options.view_px, 160, 2000);
  L.margin_px = kMarginPx;
  L.title_px = kTitlePx;
  L.legend_px = kLegendPx;
  L.width = 3 * L.view_px + 4 * kMarginPx;
  L.height = kTitlePx + L.view_px + kLegendPx;
  if (box.isEmpty()) {
    L.mm_to_px = 1;
    return L;
  }
  L.centre = box.center();
  const double extent = std::max(box.sizes().maxCoeff(), 1e-6);
  L.mm_to_px = (L.view_px - 2.0 * kPadPx) / extent;
  return L;
}

namespace {

cv::Mat draw_preview(const nlohmann::json& plan, const ReportCloud& cloud, const PreviewOptions& options) {
  const PreviewLayout L = preview_layout(plan, cloud, options);
  cv::Mat img(L.height, L.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar ink(40, 40, 40), panel(246, 244, 243);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const auto& T = plan["targets"];
  const std::size_t n = cloud.size();
  static const std::array<const char*, 3> kNames{"front (x right, z up)", "side (y right, z up)",
                                                 "top (x right, y up)"};
  // The path's moves, read from the JSON once for the three views.
  struct Move {
    Eigen::Vector3d a, b;
    cv::Scalar colour;
  };
  std::vector<Move> moves;
  for (std::size_t j = 1; j < T.size(); ++j) {
    // Between regions the part is turned and the robot starts a new routine: no move to draw.
    if (T[j - 1].value("region", 0) != T[j].value("region", 0)) continue;
    moves.push_back({target_point(T[j - 1]), target_point(T[j]), kind_bgr(move_kind(T[j - 1], T[j]))});
  }
  // The three views draw into their own panels (10 px apart; an antialiased line reaches at most
  // one pixel past its clip rectangle): in parallel, the same pixels whatever the thread count.
  tbb::parallel_for(0, 3, [&](int v) {
    const int ox = kMarginPx + v * (L.view_px + kMarginPx), oy = L.title_px;
    cv::rectangle(img, cv::Rect(ox, oy, L.view_px, L.view_px), panel, cv::FILLED);
    // Far points first so near ones cover them; ties broken by index (deterministic): sorting the
    // (depth, index) pairs gives that order.
    std::vector<std::pair<double, std::uint32_t>> order(n);
    double d0 = 0, d1 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double depth = nearness(v, cloud.points[i].cast<double>());
      order[i] = {depth, static_cast<std::uint32_t>(i)};
      d0 = i == 0 ? depth : std::min(d0, depth);
      d1 = i == 0 ? depth : std::max(d1, depth);
    }
    std::sort(order.begin(), order.end());
    cv::Mat roi = img(cv::Rect(ox, oy, L.view_px, L.view_px));
    for (const auto& [depth, i] : order) {
      const Eigen::Vector2d q = L.pixel(v, cloud.points[i].cast<double>());
      const int x = static_cast<int>(std::floor(q.x())) - ox, y = static_cast<int>(std::floor(q.y())) - oy;
      const Rgb c = i < cloud.slice.size() && cloud.slice[i] >= 0 ? slice_color(cloud.slice[i]) : Rgb{150, 150, 150};
      const double shade = d1 > d0 ? 0.55 + 0.45 * (depth - d0) / (d1 - d0) : 1.0;  // far points darker
      const cv::Vec3b bgr(static_cast<std::uint8_t>(c.b * shade), static_cast<std::uint8_t>(c.g * shade),
                          static_cast<std::uint8_t>(c.r * shade));
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx)
          if (x + dx >= 0 && y + dy >= 0 && x + dx < L.view_px && y + dy < L.view_px)
            roi.at<cv::Vec3b>(y + dy, x + dx) = bgr;
    }
    // The path on top, each move in the colour of its kind.
    const cv::Rect clip(ox, oy, L.view_px, L.view_px);
    for (const Move& m : moves) {
      const Eigen::Vector2d a = L.pixel(v, m.a), b = L.pixel(v, m.b);
      cv::Point pa(static_cast<int>(std::lround(a.x())), static_cast<int>(std::lround(a.y())));
      cv::Point pb(static_cast<int>(std::lround(b.x())), static_cast<int>(std::lround(b.y())));
      if (!cv::clipLine(clip, pa, pb)) continue;
      cv::line(img, pa, pb, m.colour, 1, cv::LINE_AA);
    }
    cv::rectangle(img, cv::Rect(ox, oy, L.view_px, L.view_px), cv::Scalar(190, 190, 190), 1);
    cv::putText(img, kNames[static_cast<std::size_t>(v)], cv::Point(ox + 6, oy + 16), font, 0.42, ink, 1, cv::LINE_AA);
  });

  // Title and legend.
  std::size_t layers = plan.contains("layers") ? plan["layers"].size() : 0;
  const std::string title = options.title.empty()
                                ? fmt::format("cleanpath: {} targets, {} layers, {} surface points", T.size(), layers, n)
                                : options.title;
  cv::putText(img, title, cv::Point(kMarginPx, 20), font, 0.55, ink, 1, cv::LINE_AA);
  int x = kMarginPx;
  const int y = L.title_px + L.view_px + 19;
  for (const char* k : {"clean", "transition", "approach", "retract"}) {
    cv::line(img, cv::Point(x, y - 4), cv::Point(x + 22, y - 4), kind_bgr(k), 2, cv::LINE_AA);
    cv::putText(img, k, cv::Point(x + 27, y), font, 0.42, ink, 1, cv::LINE_AA);
    x += 120;
  }
  // Scale bar: the largest of 1-2-5 x 10^k mm that fits in a quarter of a view.
  const double max_mm = 0.25 * L.view_px / L.mm_to_px;
  double bar = 1;
  for (double p = 1; p <= 1e6; p *= 10)
    for (const double m : {1.0, 2.0, 5.0})
      if (m * p <= max_mm) bar = m * p;
  const int bx = L.width - kMarginPx - static_cast<int>(std::lround(bar * L.mm_to_px)) - 70;
  cv::line(img, cv::Point(bx, y - 4), cv::Point(bx + static_cast<int>(std::lround(bar * L.mm_to_px)), y - 4), ink, 2);
  cv::putText(img, fmt::format("{:g} mm", bar), cv::Point(bx + static_cast<int>(std::lround(bar * L.mm_to_px)) + 6, y),
              font, 0.42, ink, 1, cv::LINE_AA);

  return img;
}

}  // namespace

PreviewImage render_preview(const nlohmann::json& plan, const ReportCloud& cloud, const PreviewOptions& options) {
  const cv::Mat img = draw_preview(plan, cloud, options);
  PreviewImage out;
  out.width = img.cols;
  out.height = img.rows;
  out.rgb.resize(static_cast<std::size_t>(img.cols) * static_cast<std::size_t>(img.rows) * 3);
  std::size_t o = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b& c = img.at<cv::Vec3b>(y, x);
      out.rgb[o++] = c[2];
      out.rgb[o++] = c[1];
      out.rgb[o++] = c[0];
    }
  return out;
}

std::vector<std::uint8_t> preview_png(const nlohmann::json& plan, const ReportCloud& cloud,
                                      const PreviewOptions& options) {
  const PreviewImage img = render_preview(plan, cloud, options);
  return encode_png(img.rgb.data(), img.width, img.height, 3, static_cast<std::size_t>(img.width) * 3);
}

void write_preview_png(const std::filesystem::path& out, const nlohmann::json& plan, const ReportCloud& cloud,
                       const PreviewOptions& options) {
  const std::vector<std::uint8_t> png = preview_png(plan, cloud, options);
  write_file_atomic(out, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace cleanpath::report
