// Projection-based angular segmentation of one layer (see segment/projection.hpp).
#include "cleanpath/segment/projection.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "cleanpath/core/error.hpp"
#include "segment/opencv.hpp"

namespace cleanpath {
namespace {

constexpr double kTwoPi = 6.28318530717958647692;

struct Grid {
  double px = 0;
  int closing = 1, margin = 3;
  std::int64_t ix0 = 0, iy0 = 0;  // absolute pixel index of column 0 / row 0
  int width = 0, height = 0;
  int col(double x) const { return static_cast<int>(static_cast<std::int64_t>(std::floor(x / px)) - ix0); }
  int row(double y) const { return static_cast<int>(static_cast<std::int64_t>(std::floor(y / px)) - iy0); }
  double cx(int c) const { return (double(c + ix0) + 0.5) * px; }
  double cy(int r) const { return (double(r + iy0) + 0.5) * px; }
};

Grid make_grid(double xmin, double xmax, double ymin, double ymax, double pixel_mm, double closing_mm) {
  Grid g;
  g.px = pixel_mm;
  for (int attempt = 0; attempt < 4; ++attempt) {
    g.closing = std::clamp(static_cast<int>(std::ceil(closing_mm / g.px - 1e-9)), 1, kMaxClosingPx);
    g.margin = g.closing + 2;
    const auto fx = static_cast<std::int64_t>(std::floor(xmin / g.px));
    const auto fy = static_cast<std::int64_t>(std::floor(ymin / g.px));
    const auto lx = static_cast<std::int64_t>(std::floor(xmax / g.px));
    const auto ly = static_cast<std::int64_t>(std::floor(ymax / g.px));
    const std::int64_t w = lx - fx + 1 + 2 * g.margin, h = ly - fy + 1 + 2 * g.margin;
    if (w <= kMaxImageSide && h <= kMaxImageSide) {
      g.ix0 = fx - g.margin;
      g.iy0 = fy - g.margin;
      g.width = static_cast<int>(w);
      g.height = static_cast<int>(h);
      return g;
    }
    // Too large: grow the pixel so the extent fits (with room for the margin and rounding).
    const double extent = std::max(xmax - xmin, ymax - ymin);
    g.px = std::max(g.px * 1.01, extent / double(kMaxImageSide - 2 * (kMaxClosingPx + 2) - 4));
  }
  fail(fmt::format("segment: a layer {:.1f} mm wide does not fit a {} pixel image",
                   std::max(xmax - xmin, ymax - ymin), kMaxImageSide));
}

}  // namespace

int sector_of_angle(double a, int n) {
  if (n <= 1) return 0;
  a = std::fmod(a, kTwoPi);
  if (a < 0) a += kTwoPi;
  const int k = static_cast<int>(std::floor(a * n / kTwoPi));
  return std::clamp(k, 0, n - 1);
}

std::vector<int> label_polar(const PointCloud& cloud, std::span<const std::uint32_t> indices, int n) {
  std::vector<int> out(indices.size());
  for (std::size_t i = 0; i < indices.size(); ++i) {
    const auto& p = cloud.positions[indices[i]];
    out[i] = sector_of_angle(std::atan2(double(p.y()), double(p.x())), n);
  }
  return out;
}

RingLabels project_ring(const PointCloud& cloud, std::span<const std::uint32_t> indices, double pixel_mm,
                        double closing_mm, double sector_width_mm, bool label_points) {
  RingLabels out;
  if (indices.empty()) return out;
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (const std::uint32_t i : indices) {
    const auto& p = cloud.positions[i];
    xmin = std::min(xmin, double(p.x()));
    xmax = std::max(xmax, double(p.x()));
    ymin = std::min(ymin, double(p.y()));
    ymax = std::max(ymax, double(p.y()));
  }
  // Bounded by the points: at most max(kFreeImagePixels, kMaxPixelsPerPoint x n) pixels.
  const double box_mm2 = (xmax - xmin) * (ymax - ymin);
  const double budget = std::max(kFreeImagePixels, kMaxPixelsPerPoint * double(indices.size()));
  const double px = std::max(pixel_mm, std::sqrt(box_mm2 / budget));
  const Grid g = make_grid(xmin, xmax, ymin, ymax, px, closing_mm);
  out.ring.pixel_mm = g.px;
  out.ring.closing_px = g.closing;
  out.ring.width = g.width;
  out.ring.height = g.height;

  // 1-2. Normalise into the image and binarise.
  cv::Mat image = cv::Mat::zeros(g.height, g.width, CV_8U);
  for (const std::uint32_t i : indices) {
    const auto& p = cloud.positions[i];
    image.at<std::uint8_t>(g.row(p.y()), g.col(p.x())) = 255;
  }
  // 3. Close small gaps (a square kernel: separable, and extensive like any closing).
  cv::Mat closed;
  const cv::Mat kernel =
      cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * g.closing + 1, 2 * g.closing + 1));
  cv::morphologyEx(image, closed, cv::MORPH_CLOSE, kernel);
  image.release();

  // 4. Outer contours -> convex hull -> W.
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(closed, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  double largest = 0;
  std::vector<double> areas(contours.size());
  for (std::size_t c = 0; c < contours.size(); ++c) {
    areas[c] = cv::contourArea(contours[c]);
    largest = std::max(largest, areas[c]);
  }
  std::vector<cv::Point> outer;
  for (std::size_t c = 0; c < contours.size(); ++c)
    if (areas[c] >= 0.02 * largest) outer.insert(outer.end(), contours[c].begin(), contours[c].end());
  std::vector<cv::Point> hull;
  if (!outer.empty()) cv::convexHull(outer, hull);
  double r_out = 0;
  for (const cv::Point& q : hull) r_out = std::max(r_out, std::hypot(g.cx(q.x), g.cy(q.y)));
  out.ring.outer_radius_mm = r_out;

  // Do the points go all the way round? Azimuth bins about two closing sizes long at r_out.
  const double bin_arc = 2.0 * std::max(closing_mm, g.px);
  const int bins = std::clamp(static_cast<int>(std::floor(kTwoPi * r_out / bin_arc)), 4, 720);
  std::vector<std::uint8_t> hit(static_cast<std::size_t>(bins), 0);
  for (const std::uint32_t i : indices) {
    const auto& p = cloud.positions[i];
    hit[static_cast<std::size_t>(sector_of_angle(std::atan2(double(p.y()), double(p.x())), bins))] = 1;
  }
  out.ring.closed = std::all_of(hit.begin(), hit.end(), [](std::uint8_t h) { return h != 0; });
  const double hull_perimeter = hull.size() >= 2 ? cv::arcLength(hull, true) * g.px : 0.0;
  out.ring.circumference_mm = out.ring.closed ? hull_perimeter : kTwoPi * r_out;

  // 5. n = ceil(W / w) sectors.
  const double nd = std::max(1.0, std::ceil(out.ring.circumference_mm / sector_width_mm - 1e-9));
  if (nd > kMaxSectors)
    fail(fmt::format(
        "segment.w_mm = {} gives {:.0f} sectors on a {:.1f} mm ring (at most {}); raise segment.w_mm",
        sector_width_mm, nd, out.ring.circumference_mm, kMaxSectors));
  const int n = static_cast<int>(nd);
  out.sectors = n;
  if (!label_points) return out;

  // 6-7. The label image holds at each set pixel the sector of its centre's azimuth, a function of
  // the pixel alone; each point takes its pixel's label. Only the pixels that hold points are ever
  // read, so the label is evaluated there and the image itself is not made (filling all of it, up
  // to 23 M pixels a layer at the default 0.25 mm, was a third of the segmentation). The same
  // labels: every point's pixel is set, since a closing never clears a set pixel.
  out.sector.resize(indices.size());
  for (std::size_t k = 0; k < indices.size(); ++k) {
    const auto& p = cloud.positions[indices[k]];
    out.sector[k] = n == 1 ? 0 : sector_of_angle(std::atan2(g.cy(g.row(p.y())), g.cx(g.col(p.x()))), n);
  }
  return out;
}

}  // namespace cleanpath
