// The slice database on disk: slices.ply, slices.csv, unfolded.png (see segment/slices_io.hpp).
#include "cleanpath/segment/slices_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/png.hpp"
#include "cleanpath/segment/layers.hpp"
#include "cleanpath/segment/projection.hpp"
#include "segment/opencv.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;

Rgb hsv_to_rgb(double h, double s, double v) {
  const double c = v * s, hp = h * 6.0, x = c * (1 - std::abs(std::fmod(hp, 2.0) - 1)), m = v - c;
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(hp) % 6) {
    case 0:
      r = c;
      g = x;
      break;
    case 1:
      r = x;
      g = c;
      break;
    case 2:
      g = c;
      b = x;
      break;
    case 3:
      g = x;
      b = c;
      break;
    case 4:
      r = x;
      b = c;
      break;
    default:
      r = c;
      b = x;
      break;
  }
  auto q = [&](double u) {
    return static_cast<std::uint8_t>(std::lround(std::clamp(u + m, 0.0, 1.0) * 255.0));
  };
  return {q(r), q(g), q(b)};
}

void check_match(const PointCloud& cloud, const Slices& slices) {
  if (slices.point_slice.size() != cloud.size())
    fail(fmt::format("segment: {} slice labels for a cloud of {} points", slices.point_slice.size(),
                     cloud.size()));
}

cv::Vec3b bgr(const Rgb& c) { return {c.b, c.g, c.r}; }

}  // namespace

Rgb slice_color(int id) {
  const double golden = 0.618033988749895;
  const double h = std::fmod(std::max(id, 0) * golden, 1.0);
  const double s = id % 2 == 0 ? 0.85 : 0.55;
  const double v = (id / 2) % 2 == 0 ? 0.95 : 0.78;
  return hsv_to_rgb(h, s, v);
}

std::string slices_csv(const Slices& slices) {
  std::string out =
      "id,layer,sector,points,centroid_x,centroid_y,centroid_z,area_mm2,angle_min_deg,angle_max_deg\n";
  for (const Slice& s : slices.slices)
    out += fmt::format("{},{},{},{},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f}\n", s.id, s.layer, s.sector,
                       s.points.size(), s.centroid.x(), s.centroid.y(), s.centroid.z(), s.area_mm2,
                       s.angle_min * 180.0 / kPi, s.angle_max * 180.0 / kPi);
  return out;
}

void write_slices_csv(const std::filesystem::path& path, const Slices& slices) {
  write_file_atomic(path, slices_csv(slices));
}

PointCloud colored_by_slice(const PointCloud& cloud, const Slices& slices) {
  check_match(cloud, slices);
  PointCloud out;
  out.positions = cloud.positions;
  out.normals = cloud.normals;
  out.intensity = cloud.intensity;
  out.colors.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) out.colors[i] = slice_color(slices.point_slice[i]);
  return out;
}

void write_slices_ply(const std::filesystem::path& path, const PointCloud& cloud, const Slices& slices,
                      const WriteOptions& options) {
  write_cloud(path, colored_by_slice(cloud, slices), options);
}

std::vector<std::uint8_t> unfolded_png(const PointCloud& cloud, const Slices& slices,
                                       const UnfoldedParams& params) {
  check_match(cloud, slices);
  const std::size_t G = slices.layers.size();
  if (G == 0) fail("segment: no layers to draw");
  // Meridian arc length at each layer boundary.
  std::vector<double> s0(G + 1, 0.0);
  for (std::size_t k = 0; k < G; ++k) s0[k + 1] = s0[k] + std::max(slices.layers[k].slant_mm, 0.0);
  const double S = std::max(s0[G], 1e-9);
  const int PW = std::clamp(params.width_px, 360, 8000);
  const double W0 = std::max(slices.layers[0].circumference_mm, 1e-9);
  const int PH = std::clamp(static_cast<int>(std::lround(PW * S / W0)), 240, 1600);
  const int ml = 90, mr = 24, mt = 44, mb = 64;
  cv::Mat img(PH + mt + mb, PW + ml + mr, CV_8UC3, cv::Scalar(255, 255, 255));

  // Which slice owns each (layer, sector) cell: from the slices' own ranges, then (for layers
  // whose points went into another layer's slice, or merged spans) from the points.
  std::vector<std::vector<int>> cell(G);
  for (std::size_t k = 0; k < G; ++k)
    cell[k].assign(static_cast<std::size_t>(std::max(1, slices.layers[k].sectors)), -1);
  for (const Slice& sl : slices.slices) {
    auto& row = cell[static_cast<std::size_t>(sl.layer)];
    const int n = static_cast<int>(row.size());
    const int len = std::max(1, static_cast<int>(std::lround((sl.angle_max - sl.angle_min) * n / kTwoPi)));
    for (int j = 0; j < len && j < n; ++j) row[static_cast<std::size_t>((sl.sector + j) % n)] = sl.id;
  }
  auto point_uv = [&](std::size_t i, int& k, double& u, double& v) {
    const auto& p = cloud.positions[i];
    k = layer_of(slices.layers, p.z());
    const Layer& L = slices.layers[static_cast<std::size_t>(k)];
    const double dz = L.z_max - L.z_min;
    const double t = dz > 0 ? std::clamp((p.z() - L.z_min) / dz, 0.0, 1.0) : 0.5;
    const double s = s0[static_cast<std::size_t>(k)] + t * L.slant_mm;
    double a = std::atan2(double(p.y()), double(p.x()));
    if (a < 0) a += kTwoPi;
    u = a / kTwoPi * PW;
    v = (1.0 - s / S) * PH;
  };
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    int k;
    double u, v;
    point_uv(i, k, u, v);
    auto& row = cell[static_cast<std::size_t>(k)];
    const auto& p = cloud.positions[i];
    const int sec = sector_of_angle(std::atan2(double(p.y()), double(p.x())), static_cast<int>(row.size()));
    if (row[static_cast<std::size_t>(sec)] < 0) row[static_cast<std::size_t>(sec)] = slices.point_slice[i];
  }

  // The mosaic of cells (light tints), then the points (full colour), then the borders.
  cv::Mat ids(PH, PW, CV_32S);
  for (int y = 0; y < PH; ++y) {
    const double s = S * (1.0 - (y + 0.5) / PH);
    const auto it = std::upper_bound(s0.begin(), s0.end(), s);
    const std::size_t k = std::min<std::size_t>(
        G - 1, static_cast<std::size_t>(std::max<std::ptrdiff_t>(1, it - s0.begin()) - 1));
    const auto& row = cell[k];
    for (int x = 0; x < PW; ++x) {
      const int sec = sector_of_angle((x + 0.5) / PW * kTwoPi, static_cast<int>(row.size()));
      const int id = row[static_cast<std::size_t>(sec)];
      ids.at<int>(y, x) = id;
      cv::Vec3b c(225, 225, 225);
      if (id >= 0) {
        const Rgb rgb = slice_color(id);
        c = cv::Vec3b(static_cast<std::uint8_t>(255 - (255 - rgb.b) * 0.35),
                      static_cast<std::uint8_t>(255 - (255 - rgb.g) * 0.35),
                      static_cast<std::uint8_t>(255 - (255 - rgb.r) * 0.35));
      }
      img.at<cv::Vec3b>(y + mt, x + ml) = c;
    }
  }
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    int k;
    double u, v;
    point_uv(i, k, u, v);
    const int x = std::clamp(static_cast<int>(u), 0, PW - 1), y = std::clamp(static_cast<int>(v), 0, PH - 1);
    img.at<cv::Vec3b>(y + mt, x + ml) = bgr(slice_color(slices.point_slice[i]));
  }
  for (int y = 0; y < PH; ++y)
    for (int x = 0; x < PW; ++x) {
      const int id = ids.at<int>(y, x);
      const bool border =
          (x + 1 < PW && ids.at<int>(y, x + 1) != id) || (y + 1 < PH && ids.at<int>(y + 1, x) != id);
      if (border) img.at<cv::Vec3b>(y + mt, x + ml) = cv::Vec3b(50, 50, 50);
    }

  // Axes.
  const cv::Scalar ink(30, 30, 30);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  cv::rectangle(img, cv::Point(ml - 1, mt - 1), cv::Point(ml + PW, mt + PH), ink, 1);
  for (int deg = 0; deg <= 360; deg += 45) {
    const int x = ml + static_cast<int>(std::lround(deg / 360.0 * PW));
    cv::line(img, cv::Point(x, mt + PH), cv::Point(x, mt + PH + 6), ink, 1);
    const std::string t = std::to_string(deg);
    int base = 0;
    const cv::Size ts = cv::getTextSize(t, font, 0.45, 1, &base);
    cv::putText(img, t, cv::Point(x - ts.width / 2, mt + PH + 22), font, 0.45, ink, 1, cv::LINE_AA);
  }
  cv::putText(img, "azimuth (deg)", cv::Point(ml + PW / 2 - 55, mt + PH + 48), font, 0.5, ink, 1,
              cv::LINE_AA);
  double step = 50;
  for (const double cand : {50.0, 100.0, 200.0, 250.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0})
    if (S / cand <= 12) {
      step = cand;
      break;
    }
  for (double s = 0; s <= S + 1e-9; s += step) {
    const int y = mt + static_cast<int>(std::lround((1.0 - s / S) * PH));
    cv::line(img, cv::Point(ml - 6, y), cv::Point(ml - 1, y), ink, 1);
    const std::string t = fmt::format("{:.0f}", s);
    int base = 0;
    const cv::Size ts = cv::getTextSize(t, font, 0.45, 1, &base);
    cv::putText(img, t, cv::Point(ml - 10 - ts.width, y + ts.height / 2), font, 0.45, ink, 1, cv::LINE_AA);
  }
  cv::putText(img, "meridian arc length from the base (mm)", cv::Point(8, mt - 10), font, 0.5, ink, 1,
              cv::LINE_AA);
  const std::string title = fmt::format("{} layers, {} slices (apex at the top)", G, slices.slices.size());
  int base = 0;
  const cv::Size ts = cv::getTextSize(title, font, 0.5, 1, &base);
  cv::putText(img, title, cv::Point(ml + PW - ts.width, mt - 10), font, 0.5, ink, 1, cv::LINE_AA);

  cv::Mat rgb;
  cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
  return encode_png(rgb.data, rgb.cols, rgb.rows, 3, rgb.step);
}

void write_unfolded_png(const std::filesystem::path& path, const PointCloud& cloud, const Slices& slices,
                        const UnfoldedParams& params) {
  const std::vector<std::uint8_t> png = unfolded_png(cloud, slices, params);
  write_file_atomic(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace cleanpath
