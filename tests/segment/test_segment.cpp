// Slices (paper 2.2.1): projection-based sectors, every point in one slice, merging, holes,
// determinism, bad parameters.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <numeric>
#include <set>

#include "cleanpath/core/error.hpp"
#include "cleanpath/segment/layers.hpp"
#include "cleanpath/segment/projection.hpp"
#include "cleanpath/segment/segment.hpp"
#include "radome_fixture.hpp"

namespace cleanpath {
namespace {

using test::TestRadome;
constexpr double kPi = 3.14159265358979323846;

const PointCloud& paraboloid_cloud() {
  static const PointCloud c = test::sample_radome({TestRadome::Kind::paraboloid, 450, 1200}, 200000, 0.3, 5);
  return c;
}

void expect_partition(const Slices& s, std::size_t n, int min_points) {
  ASSERT_EQ(s.point_slice.size(), n);
  std::size_t total = 0;
  for (std::size_t k = 0; k < s.slices.size(); ++k) {
    const Slice& sl = s.slices[k];
    EXPECT_EQ(sl.id, static_cast<int>(k));
    EXPECT_GE(static_cast<int>(sl.points.size()), min_points) << "slice " << k;
    total += sl.points.size();
    for (std::size_t j = 0; j < sl.points.size(); ++j) {
      ASSERT_EQ(s.point_slice[sl.points[j]], sl.id);
      if (j > 0) {
        ASSERT_LT(sl.points[j - 1], sl.points[j]);
      }
    }
  }
  EXPECT_EQ(total, n) << "sum of slice sizes = input size";
  for (const std::int32_t id : s.point_slice) ASSERT_TRUE(id >= 0 && id < static_cast<int>(s.slices.size()));
}

/// The adaptive layering (equal slant height): the tests of the slice database's structure count
/// its layers (the default focus layering has its own tests in test_layers.cpp).
SegmentParams adaptive() {
  SegmentParams p;
  p.layering = Layering::adaptive;
  return p;
}

TEST(Segment, EveryPointInExactlyOneSlice) {
  const PointCloud& cloud = paraboloid_cloud();
  const Slices s = segment(cloud, adaptive());
  expect_partition(s, cloud.size(), 30);
  EXPECT_EQ(s.layers.size(), 14u);
  EXPECT_TRUE(s.merged_notes.empty()) << s.merged_notes.front();
  // Slices in (layer, sector) order, each layer's sectors 0..n-1.
  std::size_t k = 0;
  for (const Layer& L : s.layers)
    for (int sec = 0; sec < L.sectors; ++sec, ++k) {
      ASSERT_LT(k, s.slices.size());
      EXPECT_EQ(s.slices[k].layer, L.index);
      EXPECT_EQ(s.slices[k].sector, sec);
      EXPECT_NEAR(s.slices[k].angle_max - s.slices[k].angle_min, 2 * kPi / L.sectors, 1e-12);
    }
  EXPECT_EQ(k, s.slices.size());
}

// W from the outer contour is the circumference of the band's widest (lowest) circle. The
// outermost points of a band lie up to about one point spacing (~4 mm here) above its lower
// edge, where r is smaller by |dr/dz| * that; noise adds up to ~3 sigma = 1 mm outwards; pixel
// centres are within half a pixel. So |W - 2 pi r(z_min)| <= 2 pi (|r'| * 4 + 1 + 0.25) mm.
TEST(Segment, CircumferenceFromTheOuterContour) {
  const TestRadome shape{TestRadome::Kind::paraboloid, 450, 1200};
  const Slices s = segment(paraboloid_cloud(), {});
  for (const Layer& L : s.layers) {
    const double z = std::max(L.z_min, 0.0);
    const double slope = std::abs(shape.radius(z + 1) - shape.radius(z));
    const double tol = 2 * kPi * (slope * 4 + 1.0 + 0.25);
    EXPECT_NEAR(L.circumference_mm, 2 * kPi * shape.radius(z), tol) << "layer " << L.index;
    EXPECT_EQ(L.sectors, std::max(1, static_cast<int>(std::ceil(L.circumference_mm / 100.0))));
  }
  EXPECT_EQ(s.layers.front().sectors, 29);  // 2 pi 450 = 2827 mm -> 29 sectors of w = 100
}

// The paper's label image against direct polar labelling, with the same n: a point can differ
// only when its pixel centre lies across a sector border, i.e. within half a pixel diagonal of it,
// and the expected fraction is about 0.3 * pixel / w = 0.075 % (< 0.1 %).
TEST(Projection, AgreesWithPolarLabelling) {
  const PointCloud& cloud = paraboloid_cloud();
  SegmentParams params;
  const Profile prof = measure_profile(cloud, 5.0);
  const auto layers = adaptive_layers(prof, params);
  std::vector<std::vector<std::uint32_t>> per_layer(layers.size());
  for (std::uint32_t i = 0; i < cloud.size(); ++i)
    per_layer[static_cast<std::size_t>(layer_of(layers, cloud.positions[i].z()))].push_back(i);
  std::size_t total = 0, differ = 0;
  double worst_border_distance = 0;
  for (std::size_t k = 0; k < layers.size(); ++k) {
    const RingLabels rl = project_ring(cloud, per_layer[k], params.pixel_mm, 6.0, params.w_mm, true);
    ASSERT_EQ(rl.ring.pixel_mm, params.pixel_mm);
    const std::vector<int> polar = label_polar(cloud, per_layer[k], rl.sectors);
    ASSERT_EQ(rl.sector.size(), polar.size());
    const double alpha = 2 * kPi / rl.sectors;
    for (std::size_t j = 0; j < polar.size(); ++j) {
      ++total;
      if (rl.sector[j] == polar[j]) continue;
      ++differ;
      const auto& p = cloud.positions[per_layer[k][j]];
      const double phi = std::atan2(double(p.y()), double(p.x()));
      const double rho = std::hypot(double(p.x()), double(p.y()));
      // Distance to the nearest border line (through the axis at angle k alpha).
      const double off = std::remainder(phi, alpha);
      const double d = rho * std::abs(std::sin(off));
      worst_border_distance = std::max(worst_border_distance, d);
      const int dk = ((rl.sector[j] - polar[j]) % rl.sectors + rl.sectors) % rl.sectors;
      EXPECT_TRUE(dk == 1 || dk == rl.sectors - 1) << "labels differ by more than one sector";
    }
  }
  const double agree = 1.0 - double(differ) / double(total);
  std::printf(
      "projection vs polar: %zu of %zu points differ (agreement %.4f %%), worst %.3f mm from a border\n",
      differ, total, 100 * agree, worst_border_distance);
  EXPECT_GE(agree, 0.999);
  EXPECT_LE(worst_border_distance, params.pixel_mm * std::sqrt(0.5) + 1e-6);
}

// Issue 15, class 4: the work is bounded by the points. A 7 m ring scanned at ~11 mm spacing
// (2000 points, as a 9 m radome of 200 k points) made a 67 M pixel image per layer (146 s for 99
// layers); now at most max(kFreeImagePixels, kMaxPixelsPerPoint x n) pixels, and the ring is still
// measured right: W within a spacing of 2 pi r, n = ceil(W / w) sectors.
TEST(Projection, ImageOfASparseLargeRingIsBoundedByItsPoints) {
  constexpr double kR = 3500, kW = 80;
  constexpr std::size_t kN = 2000;
  PointCloud c;
  std::vector<std::uint32_t> idx;
  // A conical band 80 mm high (radius kR at its foot, 40 mm less at its top), golden-ratio heights.
  for (std::size_t i = 0; i < kN; ++i) {
    const double a = 2 * kPi * double(i) / double(kN), z = 80 * std::fmod(0.6180339887 * double(i), 1.0);
    const double r = kR - 0.5 * z;
    c.positions.emplace_back(float(r * std::cos(a)), float(r * std::sin(a)), float(z));
    idx.push_back(static_cast<std::uint32_t>(i));
  }
  const double spacing = std::sqrt(2 * kPi * kR * 89.4 / double(kN));  // the band's area / points, as segment()
  const RingLabels rl = project_ring(c, idx, 0.25, 1.7 * spacing, kW, true);
  const double pixels = double(rl.ring.width) * double(rl.ring.height);
  EXPECT_LE(pixels, 1.05 * std::max(kFreeImagePixels, kMaxPixelsPerPoint * double(kN))) << rl.ring.pixel_mm;
  EXPECT_GT(rl.ring.pixel_mm, 0.25);
  EXPECT_TRUE(rl.ring.closed);
  EXPECT_NEAR(rl.ring.circumference_mm, 2 * kPi * kR, 0.01 * 2 * kPi * kR);
  EXPECT_EQ(rl.sectors, static_cast<int>(std::ceil(rl.ring.circumference_mm / kW)));
  ASSERT_EQ(rl.sector.size(), kN);
  // The labels still follow the azimuth (a pixel of ~1.7 mm on a 80 mm sector: a border strip).
  const std::vector<int> polar = label_polar(c, idx, rl.sectors);
  std::size_t differ = 0;
  for (std::size_t j = 0; j < kN; ++j) differ += rl.sector[j] != polar[j];
  EXPECT_LE(double(differ), 0.05 * double(kN));
}

TEST(Segment, PolarLabellingAlsoPartitions) {
  SegmentParams params;
  params.labelling = Labelling::polar;
  const Slices polar = segment(paraboloid_cloud(), params);
  const Slices proj = segment(paraboloid_cloud(), {});
  expect_partition(polar, paraboloid_cloud().size(), 30);
  ASSERT_EQ(polar.slices.size(), proj.slices.size());
  std::size_t same = 0;
  for (std::size_t i = 0; i < polar.point_slice.size(); ++i)
    same += polar.point_slice[i] == proj.point_slice[i];
  EXPECT_GE(double(same) / double(polar.point_slice.size()), 0.999);
}

TEST(Segment, AreasSumToTheSurfaceArea) {
  const TestRadome shape{TestRadome::Kind::paraboloid, 450, 1200};
  const Slices s = segment(paraboloid_cloud(), {});
  double a = 0;
  for (const Slice& sl : s.slices) a += sl.area_mm2;
  EXPECT_NEAR(a, shape.area(0, 1200), 0.003 * shape.area(0, 1200));
  // Centroid azimuth inside the slice's sector, centroid height inside its layer.
  for (const Slice& sl : s.slices) {
    const Layer& L = s.layers[static_cast<std::size_t>(sl.layer)];
    EXPECT_GE(sl.centroid.z(), L.z_min - 1e-6);
    EXPECT_LE(sl.centroid.z(), L.z_max + 1e-6);
    if (L.sectors > 1) {
      double phi = std::atan2(sl.centroid.y(), sl.centroid.x());
      if (phi < sl.angle_min) phi += 2 * kPi;
      EXPECT_GE(phi, sl.angle_min);
      EXPECT_LE(phi, sl.angle_max);
    }
  }
}

TEST(Segment, HolesLeaveSmallerSlicesNeverACrash) {
  const TestRadome shape{TestRadome::Kind::ellipsoid, 450, 1200};
  std::vector<test::Hole> holes;
  // Discs of 40 and 80 mm radius, one at the apex, one on a sector border at the base.
  holes.push_back({Eigen::Vector3d(0, 0, 1200), 80});
  holes.push_back(
      {Eigen::Vector3d(shape.radius(300) * std::cos(0.5), shape.radius(300) * std::sin(0.5), 300), 40});
  holes.push_back({Eigen::Vector3d(shape.radius(40), 0, 40), 80});
  holes.push_back({Eigen::Vector3d(0, shape.radius(900), 900), 120});
  const PointCloud cloud = test::sample_radome(shape, 60000, 0.3, 9, holes);
  const Slices s = segment(cloud, {});
  expect_partition(s, cloud.size(), 30);
  EXPECT_GT(s.slices.size(), 50u);
}

TEST(Segment, SmallSlicesAreMergedWithANeighbourAndReported) {
  // Remove almost all points of one sector of layer 2 (keep 5): that slice must be merged.
  const PointCloud& full = paraboloid_cloud();
  const Slices ref = segment(full, {});
  const Slice& victim =
      ref.slices[static_cast<std::size_t>(ref.layers[0].sectors + ref.layers[1].sectors + 4)];
  ASSERT_EQ(victim.layer, 2);
  std::vector<std::uint8_t> keep(full.size(), 1);
  for (std::size_t j = 5; j < victim.points.size(); ++j) keep[victim.points[j]] = 0;
  PointCloud cloud = full;
  cloud.filter(keep);
  const Slices s = segment(cloud, {});
  expect_partition(s, cloud.size(), 30);
  EXPECT_EQ(s.slices.size(), ref.slices.size() - 1);
  ASSERT_EQ(s.merged_notes.size(), 1u);
  EXPECT_NE(s.merged_notes[0].find("layer 2: sector 4 (5 points) merged with sector"), std::string::npos)
      << s.merged_notes[0];
  // The merged slice spans two sectors.
  bool found = false;
  for (const Slice& sl : s.slices)
    if (sl.layer == 2 && sl.angle_max - sl.angle_min > 1.5 * 2 * kPi / s.layers[2].sectors) found = true;
  EXPECT_TRUE(found);
}

// A scan from one side (azimuth 0..200 deg only): the ring's hull would be the hull of an arc, so
// W is 2 pi r_out and the sectors are those of the whole circle, not of the scanned arc.
TEST(Segment, OneSidedScanKeepsTheFullCircleSectors) {
  const PointCloud& full = paraboloid_cloud();
  std::vector<std::uint8_t> keep(full.size());
  for (std::size_t i = 0; i < full.size(); ++i) {
    double a = std::atan2(double(full.positions[i].y()), double(full.positions[i].x()));
    if (a < 0) a += 2 * kPi;
    keep[i] = a < 200.0 * kPi / 180.0;
  }
  PointCloud half = full;
  half.filter(keep);
  const Slices a = segment(full, adaptive()), b = segment(half, adaptive());
  expect_partition(b, half.size(), 30);
  ASSERT_EQ(a.layers.size(), b.layers.size());
  for (std::size_t k = 0; k < a.layers.size(); ++k) {
    // 2 pi r_out takes the farthest point (noise up to ~4 sigma = 1.2 mm out) where the hull
    // perimeter of a full ring averages round it; both see pixel centres (0.25 mm).
    EXPECT_NEAR(b.layers[k].circumference_mm, a.layers[k].circumference_mm, 2 * kPi * (1.2 + 0.25))
        << "layer " << k;
    EXPECT_LE(std::abs(b.layers[k].sectors - a.layers[k].sectors), 1) << "layer " << k;
  }
}

// Next to a scan gap a small slice joins its truly adjacent sector, not the one across the gap.
TEST(Segment, SmallSliceNextToAGapMergesWithTheAdjacentSector) {
  const PointCloud& full = paraboloid_cloud();
  const Slices ref = segment(full, {});
  const int first = ref.layers[0].sectors + ref.layers[1].sectors;  // id of layer 2, sector 0
  std::vector<std::uint8_t> keep(full.size(), 1);
  for (int sec = 5; sec <= 21; ++sec) {
    const Slice& sl = ref.slices[static_cast<std::size_t>(first + sec)];
    ASSERT_EQ(sl.layer, 2);
    for (std::size_t j = sec == 21 ? 3 : 0; j < sl.points.size(); ++j) keep[sl.points[j]] = 0;
  }
  PointCloud cloud = full;
  cloud.filter(keep);
  const Slices s = segment(cloud, {});
  expect_partition(s, cloud.size(), 30);
  bool merged_note = false;
  for (const std::string& note : s.merged_notes) {
    if (note.find("layer 2: sector 21 (3 points) merged with sector 22") != std::string::npos) merged_note = true;
    EXPECT_EQ(note.find("merged with sector 4"), std::string::npos) << note;
  }
  EXPECT_TRUE(merged_note) << "no merge of layer 2 sector 21 into 22";
}

TEST(Segment, TinyCloudIsOneSlice) {
  PointCloud cloud;
  for (int i = 0; i < 10; ++i)
    cloud.positions.emplace_back(100.0f * std::cos(i * 0.6f), 100.0f * std::sin(i * 0.6f), float(i));
  const Slices s = segment(cloud, {});
  ASSERT_EQ(s.slices.size(), 1u);
  EXPECT_EQ(s.slices[0].points.size(), 10u);
}

TEST(Segment, SameResultForAnyThreadCount) {
  const PointCloud& cloud = paraboloid_cloud();
  Slices one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = segment(cloud, {});
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 4);
    two = segment(cloud, {});
  }
  EXPECT_EQ(one.point_slice, two.point_slice);
  ASSERT_EQ(one.slices.size(), two.slices.size());
  for (std::size_t k = 0; k < one.slices.size(); ++k) {
    EXPECT_EQ(one.slices[k].centroid, two.slices[k].centroid);
    EXPECT_EQ(one.slices[k].area_mm2, two.slices[k].area_mm2);
  }
}

TEST(Segment, PaperLayeringGivesHcosThetaBands) {
  SegmentParams params;
  params.layering = Layering::paper;
  const Slices s = segment(paraboloid_cloud(), params);
  expect_partition(s, paraboloid_cloud().size(), 30);
  double zmin = 1e9, zmax = -1e9;
  for (const auto& q : paraboloid_cloud().positions) {
    zmin = std::min(zmin, double(q.z()));
    zmax = std::max(zmax, double(q.z()));
  }
  // G = ceil(H / (h cos theta)), H = 1200 mm plus the noise at both ends: 15 or 16 layers of
  // dh = 100 cos(36.87 deg) = 79.9999 mm.
  const double dh = 100.0 * std::cos(36.87 * kPi / 180.0);
  EXPECT_EQ(s.layers.size(), static_cast<std::size_t>(std::ceil((zmax - zmin) / dh)));
  for (std::size_t k = 0; k + 1 < s.layers.size(); ++k)
    EXPECT_NEAR(s.layers[k].z_max - s.layers[k].z_min, dh, 1e-9);
}

TEST(Segment, OverlapShrinksTheBandsAndSectors) {
  SegmentParams params = adaptive();
  params.overlap = 0.2;
  const Slices s = segment(paraboloid_cloud(), params);
  expect_partition(s, paraboloid_cloud().size(), 30);
  EXPECT_EQ(s.layers.size(), 17u);  // ceil(1321 / 80)
  for (const Layer& L : s.layers) EXPECT_LE(L.slant_mm, 80.0 + 1e-9);
  EXPECT_EQ(s.layers.front().sectors, 36);  // ceil(2827 / 80)
}

void expect_error(const SegmentParams& p, const std::string& key) {
  try {
    segment(paraboloid_cloud(), p);
    ADD_FAILURE() << "expected an Error naming " << key;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
  }
}

TEST(Segment, BadParametersAreErrors) {
  SegmentParams p;
  p.h_mm = 0;
  expect_error(p, "segment.h_mm");
  p = {};
  p.h_mm = std::nan("");
  expect_error(p, "segment.h_mm");
  p = {};
  p.theta_rad = kPi / 2;
  expect_error(p, "segment.theta_deg");
  p = {};
  p.theta_rad = -0.1;
  expect_error(p, "segment.theta_deg");
  p = {};
  p.overlap = 1.0;
  expect_error(p, "segment.overlap");
  p = {};
  p.overlap = -0.1;
  expect_error(p, "segment.overlap");
  p = {};
  p.w_mm = -5;
  expect_error(p, "segment.w_mm");
  p = {};
  p.pixel_mm = 0;
  expect_error(p, "segment.pixel_mm");
  p = {};
  p.min_points = 0;
  expect_error(p, "segment.min_points");
  p = {};
  p.w_mm = 0.01;
  expect_error(p, "segment.w_mm");  // too many sectors
  EXPECT_THROW(parse_layering("spiral"), Error);
  EXPECT_THROW(parse_labelling("pixel"), Error);
  EXPECT_EQ(parse_layering("paper"), Layering::paper);
  EXPECT_EQ(parse_labelling(labelling_name(Labelling::polar)), Labelling::polar);
}

TEST(Segment, EmptyCloudIsAnError) {
  try {
    segment(PointCloud{}, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no points"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cleanpath
