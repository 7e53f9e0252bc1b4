// The outer skin of hollow shells (align/outer_skin.hpp) against the simulator's labels: the inner
// skin and the rim face removed, the outer skin kept, the wall measured; single sheets untouched.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "cleanpath/align/outer_skin.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/preprocess/preprocess.hpp"

namespace cleanpath {
namespace {

struct Counts {
  std::size_t outer = 0, outer_kept = 0, inner = 0, inner_kept = 0, rim_far_kept = 0, stand = 0, stand_kept = 0;
};

/// Which labelled points survived (the kept cloud is in input order: match by position).
Counts count_kept(const SynthResult& s, const OuterSkinResult& r, double wall) {
  Counts c;
  std::size_t j = 0;
  const Eigen::Isometry3d to_shape = s.truth.pose.inverse();
  const double R = 0.5 * s.truth.shape.diameter_mm;
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    const bool kept = j < r.cloud.size() && r.cloud.positions[j] == s.cloud.positions[i];
    if (kept) ++j;
    const std::uint8_t l = s.label[i];
    if (l == 0) ++c.outer, c.outer_kept += kept;
    if (l == 2) ++c.stand, c.stand_kept += kept;
    if (l == 3) {
      const Eigen::Vector3d q = to_shape * s.cloud.positions[i].cast<double>();
      const bool rim = std::abs(q.z()) < 1e-3 + 4 * 0.3;
      // A rim face point more than 3/4 of the wall from the outer wall is past any cut of a clean gap.
      if (rim && std::hypot(q.x(), q.y()) < R - 0.75 * wall) c.rim_far_kept += kept;
      if (!rim) ++c.inner, c.inner_kept += kept;
    }
  }
  EXPECT_EQ(j, r.cloud.size());
  return c;
}

TEST(OuterSkin, HollowShellsKeepTheOuterSkinOnly) {
  struct Case {
    RadomeShapeKind kind;
    double length, diameter, wall;
    bool flip;
    const char* pose;
  };
  for (const Case& k : {Case{RadomeShapeKind::tangent_ogive, 1200, 900, 12, true, "random"},
                        Case{RadomeShapeKind::ellipsoid, 500, 900, 10, false, "random"},
                        Case{RadomeShapeKind::blunted_cone, 900, 700, 8, true, "identity"},
                        Case{RadomeShapeKind::von_karman, 1400, 800, 12, false, "random"}}) {
    SynthParams sp;
    sp.shape.kind = k.kind;
    sp.shape.length_mm = k.length;
    sp.shape.diameter_mm = k.diameter;
    sp.points = 60000;
    sp.noise_mm = 0.3;
    sp.inner_wall_mm = k.wall;
    sp.flip = k.flip;
    sp.pose = k.pose;
    sp.seed = 5;
    const SynthResult s = synth_radome(sp);
    SCOPED_TRACE(shape_name(k.kind));
    const OuterSkinResult r = extract_outer_skin(s.cloud, {});
    ASSERT_TRUE(r.second_sheet);
    ASSERT_TRUE(r.applied);
    const Counts c = count_kept(s, r, k.wall);
    RecordProperty(shape_name(k.kind), fmt::format("outer kept {}/{}, inner kept {}/{}, rim far kept {}, wall {:.2f} cut "
                                                   "{:.2f} removed {:.3f} m2",
                                                   c.outer_kept, c.outer, c.inner_kept, c.inner, c.rim_far_kept,
                                                   r.wall_mm, r.cut_mm, r.removed_area_m2));
    // (Measured: every outer point kept but 6 of 60000 on the dome; no inner point kept; no rim
    // point farther than 3/4 of the wall from the outer wall.) A point is lost only to its noise
    // (0.3 mm against a cut of half the wall).
    EXPECT_GE(c.outer_kept, 0.995 * c.outer);
    EXPECT_LE(c.inner_kept, 0.002 * c.inner);
    EXPECT_EQ(c.rim_far_kept, 0u);
    EXPECT_EQ(r.removed_below, 0u);
    // The wall: the inner sheet's offset from the envelope, which lies ~2 sigma out (0.6 mm).
    EXPECT_NEAR(r.wall_mm, k.wall, 1.0);
    // The removed area: the inner skin and the rim face (labels 3) at the outer skin's density.
    const double removed_true = static_cast<double>(s.truth.inner_points + s.truth.rim_points) / 60000 * sp.shape.area_mm2() * 1e-6;
    EXPECT_NEAR(r.removed_area_m2, removed_true, 0.05 * removed_true);
    EXPECT_LE(r.cut_mm, 0.75 * k.wall);
    EXPECT_GE(r.cut_mm, 0.25 * k.wall);
  }
}

TEST(OuterSkin, SingleSheetsPassUnchangedInAuto) {
  for (const bool flip : {false, true}) {
    SynthParams sp;
    sp.shape.kind = RadomeShapeKind::paraboloid;
    sp.shape.length_mm = 1000;
    sp.shape.diameter_mm = 800;
    sp.points = 60000;
    sp.noise_mm = 0.5;
    sp.views = 4;
    sp.flip = flip;
    sp.pose = "random";
    const SynthResult s = synth_radome(sp);
    const OuterSkinResult r = extract_outer_skin(s.cloud, {});
    EXPECT_FALSE(r.second_sheet);
    EXPECT_FALSE(r.applied);
    EXPECT_EQ(r.cloud.positions, s.cloud.positions);
    // Forced on, a single sheet loses only what lies beyond the cut (>= 2 mm, 4 sigma) below the
    // envelope: noise tails and chords across sparse cells (measured 1.0 % of a 4-view scan).
    OuterSkinParams on;
    on.mode = OuterSkinMode::on;
    const OuterSkinResult f = extract_outer_skin(s.cloud, on);
    EXPECT_TRUE(f.applied);
    EXPECT_LT(f.removed_inside + f.removed_below, s.cloud.size() / 50);
    OuterSkinParams off;
    off.mode = OuterSkinMode::off;
    EXPECT_EQ(extract_outer_skin(s.cloud, off).cloud.positions, s.cloud.positions);
  }
}

// A stand scanned at about the part's density (plate 10 mm under the rim, four legs): separated
// below the base plane, single sheet or hollow, base down or apex down.
TEST(OuterSkin, StandsBelowTheRimAreSeparated) {
  for (const double wall : {0.0, 12.0}) {
    SynthParams sp;
    sp.points = 60000;
    sp.noise_mm = 0.3;
    sp.stand = true;
    sp.stand_fraction = 0.3;
    sp.inner_wall_mm = wall;
    sp.flip = wall > 0;
    sp.pose = "random";
    const SynthResult s = synth_radome(sp);
    SCOPED_TRACE(wall);
    const OuterSkinResult r = extract_outer_skin(s.cloud, {});
    ASSERT_TRUE(r.applied);
    EXPECT_EQ(r.second_sheet, wall > 0);
    const Counts c = count_kept(s, r, std::max(wall, 1.0));
    RecordProperty(fmt::format("wall{}", wall), fmt::format("stand kept {}/{}, outer kept {}/{}, removed below {}",
                                                            c.stand_kept, c.stand, c.outer_kept, c.outer, r.removed_below));
    // Every stand point lies 10 mm or more under the rim (0.3 mm noise on the part): all removed,
    // and only they below the base plane.
    EXPECT_EQ(c.stand_kept, 0u);
    EXPECT_EQ(r.removed_below, c.stand);
    EXPECT_GE(c.outer_kept, 0.995 * c.outer);
    if (wall > 0) EXPECT_LE(c.inner_kept, 0.002 * c.inner);
    else EXPECT_EQ(r.removed_inside, 0u);
  }
}

TEST(OuterSkin, ModesAndBadParameters) {
  EXPECT_EQ(parse_outer_skin_mode("auto"), OuterSkinMode::automatic);
  EXPECT_EQ(parse_outer_skin_mode("on"), OuterSkinMode::on);
  EXPECT_EQ(parse_outer_skin_mode("off"), OuterSkinMode::off);
  EXPECT_THROW(parse_outer_skin_mode("maybe"), Error);
  OuterSkinParams p;
  p.max_wall_mm = 0;
  EXPECT_THROW(validate(p), Error);
  p = {};
  p.min_second_sheet = 1;
  EXPECT_THROW(validate(p), Error);
  // Forced on, input without a first axis is an error; auto passes it unchanged (align reports it).
  PointCloud plane;
  for (int i = 0; i < 50; ++i)
    for (int j = 0; j < 50; ++j) plane.positions.emplace_back(10.0f * i, 10.0f * j, 0.0f);
  EXPECT_EQ(extract_outer_skin(plane, {}).cloud.positions, plane.positions);
  p = {};
  p.mode = OuterSkinMode::on;
  EXPECT_THROW(extract_outer_skin(plane, p), Error);
}

}  // namespace
}  // namespace cleanpath
