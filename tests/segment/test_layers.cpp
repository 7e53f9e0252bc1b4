// Height layers (paper 2.2.1) and the measured meridian profile, against analytic radomes.
#include <gtest/gtest.h>

#include <cmath>

#include "cleanpath/core/error.hpp"
#include "cleanpath/segment/layers.hpp"
#include "radome_fixture.hpp"

namespace cleanpath {
namespace {

using test::TestRadome;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Case {
  TestRadome shape;
  const char* name;
};

// Band slant heights of adaptive layering equal p' = S/G (<= h) on the TRUE surface. Error budget:
// each boundary's true arc length is off by the profile vertex's distance from the true meridian,
// which is inside its bin (< b/2 for z bins of b = 5 mm; the median r over an area-uniform bin
// matches the bin's mean z to first order), and by the noise on a median of ~1000 points
// (0.3 mm / 30, negligible); the chord error of the polyline is O(b^2 kappa), also negligible. So
// every band must be within b/2 = 2.5 mm of p' (measured: < 1 mm).
TEST(AdaptiveLayers, SlantHeightsEqualOnTheTrueSurface) {
  for (const Case& c : {Case{{TestRadome::Kind::paraboloid, 450, 1200}, "paraboloid"},
                        Case{{TestRadome::Kind::ellipsoid, 450, 1200}, "ellipsoid"},
                        Case{{TestRadome::Kind::ellipsoid, 450, 400}, "squat ellipsoid"}}) {
    SCOPED_TRACE(c.name);
    const PointCloud cloud = test::sample_radome(c.shape, 200000, 0.3, 7);
    SegmentParams params;
    const double bin = profile_bin_mm(params, cloud.size(), c.shape.L);
    EXPECT_DOUBLE_EQ(bin, 5.0);
    const Profile prof = measure_profile(cloud, bin);
    const double S_true = c.shape.arc(0, c.shape.L);
    EXPECT_NEAR(prof.length(), S_true, 2.0) << "total meridian length";
    const auto layers = adaptive_layers(prof, params);
    const int G = static_cast<int>(std::ceil(S_true / params.h_mm));
    ASSERT_EQ(static_cast<int>(layers.size()), G);
    const double pitch = prof.length() / G;
    EXPECT_LE(pitch, params.h_mm);
    double worst = 0;
    for (const Layer& L : layers) {
      const double s = c.shape.arc(L.z_min, L.z_max);
      worst = std::max(worst, std::abs(s - pitch));
      EXPECT_NEAR(s, pitch, bin / 2) << "layer " << L.index << " z " << L.z_min << ".." << L.z_max;
      EXPECT_NEAR(L.slant_mm, pitch, 1e-6);
    }
    std::printf("[ %s ] S %.2f (true %.2f), G %d, pitch %.3f, worst band error %.3f mm\n", c.name,
                prof.length(), S_true, G, pitch, worst);
    // The cap is the last layer and ends at the apex.
    EXPECT_NEAR(layers.back().z_max, c.shape.L, 2.0);
    EXPECT_NEAR(layers.front().z_min, 0.0, 1.5);
  }
}

TEST(PaperLayers, EqualHeightsHcosTheta) {
  const TestRadome shape{TestRadome::Kind::paraboloid, 450, 1200};
  const PointCloud cloud = test::sample_radome(shape, 50000, 0.0, 3);
  SegmentParams params;
  params.layering = Layering::paper;
  const Profile prof = measure_profile(cloud, profile_bin_mm(params, cloud.size(), shape.L));
  const auto layers = paper_layers(prof, params);
  const double dh = 100.0 * std::cos(36.87 * kDeg);  // 80 mm
  const double H = prof.z_max() - prof.z_min();
  ASSERT_EQ(static_cast<int>(layers.size()), static_cast<int>(std::ceil(H / dh)));
  for (std::size_t k = 0; k + 1 < layers.size(); ++k) {
    EXPECT_NEAR(layers[k].z_max - layers[k].z_min, dh, 1e-9);
    EXPECT_DOUBLE_EQ(layers[k].z_max, layers[k + 1].z_min);
  }
  // The paper's fixed theta is wrong where the wall is not at theta: near the base of this
  // paraboloid the wall is steep, so the slant of an 80 mm high band is close to 80, not 100 mm;
  // near the apex it is far above 100.
  EXPECT_LT(layers.front().slant_mm, 90.0);
  EXPECT_GT(layers.back().slant_mm, 100.0);
}

TEST(Profile, FollowsTheAnalyticRadius) {
  const TestRadome shape{TestRadome::Kind::ellipsoid, 450, 1200};
  const PointCloud cloud = test::sample_radome(shape, 200000, 0.3, 11);
  const Profile prof = measure_profile(cloud, 5.0);
  for (double z = 10; z < 1150; z += 37) EXPECT_NEAR(prof.radius_at(z), shape.radius(z), 2.0) << "z " << z;
  EXPECT_NEAR(prof.area_between(0, 1200), shape.area(0, 1200), 0.002 * shape.area(0, 1200));
  EXPECT_NEAR(prof.z_at_arc(prof.arc_at(600.0)), 600.0, 1e-9);
}

TEST(Layers, LayerOfAssignsByZ) {
  std::vector<Layer> layers(3);
  for (int k = 0; k < 3; ++k) layers[k] = {k, 10.0 * k, 10.0 * (k + 1), 0, 0, 0};
  EXPECT_EQ(layer_of(layers, -5), 0);
  EXPECT_EQ(layer_of(layers, 0), 0);
  EXPECT_EQ(layer_of(layers, 9.999), 0);
  EXPECT_EQ(layer_of(layers, 10), 1);
  EXPECT_EQ(layer_of(layers, 29), 2);
  EXPECT_EQ(layer_of(layers, 100), 2);
}

TEST(Layers, TooManyLayersIsAnError) {
  const PointCloud cloud = test::sample_radome({TestRadome::Kind::paraboloid, 450, 1200}, 2000, 0.0, 3);
  SegmentParams params;
  params.h_mm = 0.001;
  const Profile prof = measure_profile(cloud, 5.0);
  try {
    adaptive_layers(prof, params);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("segment.h_mm"), std::string::npos) << e.what();
  }
}

// ---- focus layering (issue 16), against the analytic sphere ----

/// The meridian of a hemisphere of radius R (base at z = 0, apex at z = R), every 0.25 mm of arc.
Profile sphere_profile(double R) {
  Profile p;
  const double S = R * 3.14159265358979323846 / 2;
  for (double s = 0;; s += 0.25) {
    s = std::min(s, S);
    p.z.push_back(R * std::sin(s / R));
    p.r.push_back(R * std::cos(s / R));
    p.s.push_back(s);
    if (s >= S) break;
  }
  p.r.back() = 0;
  p.bin_mm = 0.25;
  return p;
}

// The line's reach on a sphere, from the geometry alone: at arc x from the ring the surface is
// R (1 - cos(x/R)) behind the tangent plane and R sin(x/R) along it; the normal has turned x/R. The
// reach is the smallest x where the depth exceeds d - allowance - along tan(tilt allowance), the
// turn exceeds the incidence limit less its allowance, or `along` exceeds h/2.
double sphere_reach(double R, const SegmentParams& p) {
  const double tilt = std::tan(kTiltAllowanceDeg * kDeg);
  const double turn = p.max_incidence_rad - kIncidenceAllowanceDeg * kDeg;
  for (double x = 0;; x += 0.01) {
    const double depth = R * (1 - std::cos(x / R)), along = R * std::sin(x / R);
    if (along > p.h_mm / 2 || depth > p.focal_depth_mm - kFocusAllowanceMm - along * tilt || x / R > turn) return x;
  }
}

TEST(FocusLayers, TheReachOnASphereIsTheAnalyticOne) {
  for (const double R : {150.0, 405.0, 1000.0, 5000.0}) {  // focus-, focus-, focus- and length-limited
    SCOPED_TRACE(R);
    const Profile prof = sphere_profile(R);
    const SegmentParams params;
    const double expect = sphere_reach(R, params);
    for (const double s : {0.3 * prof.length(), 0.5 * prof.length()}) {
      // The step is 0.5 mm and each tangent the chord over +-5 mm (its error on a sphere is 0).
      EXPECT_NEAR(focus_reach(prof, s, +1, params).mm, expect, 0.6) << "s " << s;
      EXPECT_NEAR(focus_reach(prof, s, -1, params).mm, expect, 0.6) << "s " << s;
    }
    EXPECT_TRUE(focus_reach(prof, 3.0, -1, params).ends);  // the base is 3 mm away: reached
  }
  // Tighter optics, shorter reach: the depth of focus decides on a 405 mm sphere.
  SegmentParams tight;
  tight.focal_depth_mm = 1.0;
  EXPECT_LT(focus_reach(sphere_profile(405), 300, +1, tight).mm, focus_reach(sphere_profile(405), 300, +1, {}).mm - 5);
}

TEST(FocusLayers, RingsReachTheBaseEachOtherBySeamAndTheApex) {
  for (const double R : {405.0, 1000.0}) {
    SCOPED_TRACE(R);
    const Profile prof = sphere_profile(R);
    SegmentParams params;
    const auto layers = focus_layers(prof, params);
    ASSERT_GE(layers.size(), 2u);
    const double reach = sphere_reach(R, params);
    double prev_top = 0;
    for (std::size_t k = 0; k < layers.size(); ++k) {
      const Layer& L = layers[k];
      ASSERT_TRUE(std::isfinite(L.ring_z));
      const double c = prof.arc_at(L.ring_z);
      const double lo = c - focus_reach(prof, c, -1, params).mm, hi = c + focus_reach(prof, c, +1, params).mm;
      if (k == 0) {
        EXPECT_LE(lo, 0.5) << "the first ring reaches the base";
      } else {
        EXPECT_LE(lo, prev_top - params.seam_mm + 0.5) << "ring " << k << " overlaps ring " << k - 1 << " by the seam";
        // No lower than it needs to be, but for the last: it goes as low as still reaching the
        // apex (the largest ring that does: the gentlest for the robot's wrist).
        if (k + 1 < layers.size()) {
          EXPECT_GE(lo, prev_top - params.seam_mm - 1.0) << "ring " << k << " no lower than needed";
        }
      }
      // The band the layer's points are cut to lies inside what its ring covers.
      EXPECT_GE(prof.arc_at(L.z_min), lo - 0.5);
      EXPECT_LE(prof.arc_at(L.z_max), hi + 0.5);
      EXPECT_NEAR(L.ring_r, R * std::cos(c / R), 0.05);
      prev_top = hi;
    }
    // The last ring reaches the apex, or the next one would be smaller than the smallest ring.
    const Layer& last = layers.back();
    const double c = prof.arc_at(last.ring_z);
    EXPECT_TRUE(focus_reach(prof, c, +1, params).ends || R * std::cos((c + 0.5) / R) < kMinRingRadiusMm + 2 * reach);
    // Pitch: 2 x reach - seam on a sphere, so about S / (2 reach - seam) rings.
    const double expect = prof.length() / (2 * reach - params.seam_mm);
    EXPECT_NEAR(double(layers.size()), expect, 0.15 * expect + 1.5);
  }
}

}  // namespace
}  // namespace cleanpath
