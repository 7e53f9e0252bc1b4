// Hollow shells through the whole job (issue 17), against the ground truth: a radome scanned inside
// and out (inner skin, rim face) lying apex down, a closed CAD-like solid (outer skin, inner skin
// 10 mm in, rim face) read from a binary STL, the same part either way up, the real wok scan, and
// the real wok made double-walled.
// Every laser-on focal point must lie within the depth of focus of the OUTER true surface, the head
// outside it, and the true outer surface must be covered (>= 99 %).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/preprocess/preprocess.hpp"
#include "support/test_support.hpp"
#include "support/true_surface.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = std::numbers::pi;

/// The plan of `r` against the true outer surface `shape` (shape_to_part: the true pose and the
/// found frame): laser-on focal points off the outer surface, heads inside it, true coverage.
struct OuterCheck {
  std::size_t on = 0, off_surface = 0, head_inside = 0;
  double worst_mm = 0;
  test::TrueCoverage cov;
};

OuterCheck check_outer(const RadomeShape& shape, const Eigen::Isometry3d& shape_to_part, const JobResult& r, const JobConfig& job) {
  OuterCheck c;
  const Eigen::Isometry3d part_to_shape = shape_to_part.inverse();
  const CoverageParams cp = coverage_params(job);
  for (const Target& t : r.plan.path.targets) {
    if (t.kind != TargetKind::clean || !(t.laser || t.dwell_s > 0)) continue;
    ++c.on;
    const double d = shape.distance_to_surface(part_to_shape * t.focus);
    c.worst_mm = std::max(c.worst_mm, d);
    if (d > cp.focal_depth_mm) ++c.off_surface;
    const Eigen::Vector3d q = part_to_shape * t.position;
    if (q.z() >= 0 && q.z() <= shape.length_mm && std::hypot(q.x(), q.y()) < shape.radius_at(q.z())) ++c.head_inside;
  }
  const test::TrueSamples ts = test::true_samples(shape, shape_to_part, 2.5);
  c.cov = test::true_coverage(ts, r, cp, shape.length_mm);
  return c;
}

/// Issue 17's bar: every laser-on focal point within the depth of focus of the outer true surface,
/// no head inside the part, >= 99 % of the outer skin covered.
void expect_on_the_outer_skin(const OuterCheck& c) {
  EXPECT_GT(c.on, 100u);
  EXPECT_EQ(c.off_surface, 0u) << c.off_surface << " of " << c.on << " laser-on focal points off the outer skin (worst "
                               << c.worst_mm << " mm)";
  EXPECT_EQ(c.head_inside, 0u);
  EXPECT_GE(c.cov.coverage, 0.99);
  EXPECT_GE(c.cov.part_coverage, 0.99);
}

struct HollowCase {
  const char* name;
  RadomeShapeKind kind;
  double length, diameter, wall;
};
void PrintTo(const HollowCase& c, std::ostream* os) { *os << c.name; }

class HollowApexDown : public ::testing::TestWithParam<HollowCase> {};

TEST_P(HollowApexDown, PlansTheOuterSkinInFocusAndCoversIt) {
  const HollowCase& k = GetParam();
  SynthParams sp;
  sp.shape.kind = k.kind;
  sp.shape.length_mm = k.length;
  sp.shape.diameter_mm = k.diameter;
  sp.points = 150000;
  sp.noise_mm = 0.3;
  sp.inner_wall_mm = k.wall;
  sp.flip = true;
  sp.pose = "random";
  sp.seed = 7;
  const SynthResult s = synth_radome(sp);
  const JobConfig job;
  const JobResult r = run_pipeline(s.cloud, job, k.name);
  ASSERT_TRUE(r.outer_skin.applied);
  EXPECT_NEAR(r.outer_skin.wall_mm, k.wall, 1.0);
  // +z from the base to the apex although the part lay apex down: the true axis within 0.1 deg.
  const Eigen::Isometry3d shape_to_part = r.frame.scan_to_part * s.truth.pose;
  EXPECT_GT(shape_to_part.linear()(2, 2), std::cos(0.1 * kPi / 180));
  const OuterCheck c = check_outer(sp.shape, shape_to_part, r, job);
  RecordProperty("true_coverage", std::to_string(c.cov.coverage));
  RecordProperty("true_part_coverage", std::to_string(c.cov.part_coverage));
  RecordProperty("worst_focus_mm", std::to_string(c.worst_mm));
  expect_on_the_outer_skin(c);
}

INSTANTIATE_TEST_SUITE_P(Shapes, HollowApexDown,
                         ::testing::Values(HollowCase{"ogive_wall12", RadomeShapeKind::tangent_ogive, 1200, 900, 12},
                                           HollowCase{"dome_wall10", RadomeShapeKind::ellipsoid, 500, 900, 10}),
                         [](const auto& info) { return std::string(info.param.name); });

// The same part (same samples in the shape frame) scanned base down and apex down: the same part
// frame and the same plan in it. The azimuth zero is given as the shape's x in the scan (otherwise
// it follows the scan's X, which the flip turns).
TEST(EitherWayUp, SamePartSamePlanInThePartFrame) {
  SynthParams sp;
  sp.shape.kind = RadomeShapeKind::tangent_ogive;
  sp.points = 120000;
  sp.noise_mm = 0.3;
  sp.inner_wall_mm = 12;
  sp.pose = "random";
  sp.seed = 9;
  JobResult res[2];
  Eigen::Isometry3d shape_to_part[2];
  for (int f = 0; f < 2; ++f) {
    sp.flip = f == 1;
    const SynthResult s = synth_radome(sp);
    JobConfig job;
    job.align.azimuth_ref = s.truth.pose.linear() * Eigen::Vector3d::UnitX();
    res[f] = run_pipeline(s.cloud, job, f ? "apex down" : "base down");
    shape_to_part[f] = res[f].frame.scan_to_part * s.truth.pose;
  }
  // The frames: both the shape frame up to the fit's error (0.3 mm noise on 100 k points: the axis
  // to ~0.01 deg, the base plane to ~0.1 mm); 0.1 deg and 0.5 mm.
  const Eigen::Isometry3d d = shape_to_part[0] * shape_to_part[1].inverse();
  EXPECT_LT(Eigen::AngleAxisd(d.linear()).angle(), 0.1 * kPi / 180);
  EXPECT_LT(d.translation().norm(), 0.5);
  // The plans: the same layers, and every laser-on focal point of one within 1 mm (the frames'
  // difference at 1.2 m plus the rings' placement on two noisy models) of the other's path on the
  // same layer (the segments between its consecutive cleaning targets, the ring closed: the targets
  // along a ring need not fall at the same azimuths, and which short spots the support map takes
  // for scan gaps, laser off, differs between two scans of the part; the laser-on length is
  // compared below).
  ASSERT_EQ(res[0].slices.layers.size(), res[1].slices.layers.size());
  struct Seg {
    Eigen::Vector3d a, b;
    int layer;
  };
  std::vector<Seg> segs;
  {
    const auto& tb = res[1].plan.path.targets;
    std::map<int, std::vector<Eigen::Vector3d>> ring;
    for (const Target& t : tb)
      if (t.kind == TargetKind::clean) ring[t.layer].push_back(t.focus);
    for (const auto& [layer, f] : ring)
      for (std::size_t i = 0; i < f.size(); ++i) segs.push_back({f[i], f[(i + 1) % f.size()], layer});
  }
  ASSERT_GT(segs.size(), 100u);
  std::size_t n = 0, far = 0;
  double worst = 0;
  for (const Target& t : res[0].plan.path.targets) {
    if (t.kind != TargetKind::clean || !t.laser) continue;
    double best = 1e300;
    for (const Seg& g : segs) {
      if (g.layer != t.layer) continue;
      const Eigen::Vector3d e = g.b - g.a;
      const double u = std::clamp(e.dot(t.focus - g.a) / std::max(e.squaredNorm(), 1e-12), 0.0, 1.0);
      best = std::min(best, (g.a + u * e - t.focus).norm());
    }
    worst = std::max(worst, best);
    ++n;
    far += best > 1.0;
  }
  RecordProperty("worst_mm", std::to_string(worst));
  EXPECT_GT(n, 100u);
  // (Measured 8 to 69 of ~4500 beyond 1 mm, the worst 1.5-1.7 mm, at the ends of laser-off spots,
  // which move with the points each scan keeps.) None may be out of the depth of focus (2 mm) of
  // the other plan's path, and few beyond half of it.
  EXPECT_LE(far, n / 50) << far << " of " << n << " focal points more than 1 mm off the other plan's path (worst " << worst
                         << " mm)";
  EXPECT_LE(worst, coverage_params(JobConfig{}).focal_depth_mm);
  // The same laser-on length: the same rings, arcs and seams.
  auto on_length = [](const JobResult& r) {
    double len = 0;
    const auto& ts = r.plan.path.targets;
    for (std::size_t i = 1; i < ts.size(); ++i)
      if (ts[i].laser && ts[i - 1].laser) len += (ts[i].focus - ts[i - 1].focus).norm();
    return len;
  };
  EXPECT_NEAR(on_length(res[0]), on_length(res[1]), 0.005 * on_length(res[0]));
}

// ---- A closed CAD solid: outer skin, inner skin 10 mm in, rim face, as a binary STL -------------

/// A revolved closed solid of `shape`: the outer skin (rows of the profile, `na` segments round),
/// the inner skin offset `wall` inward along the profile normal (to where it meets the axis) and
/// the rim face between them at z = 0; triangles wound outward of the solid.
PointCloud hollow_mesh(const RadomeShape& shape, double wall, int rows, int na) {
  PointCloud m;
  auto ring = [&](double r, double z) {
    const auto first = static_cast<std::uint32_t>(m.positions.size());
    for (int j = 0; j < na; ++j) {
      const double a = 2 * kPi * j / na;
      m.positions.emplace_back(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)), static_cast<float>(z));
    }
    return first;
  };
  auto band = [&](std::uint32_t lo, std::uint32_t hi, bool outward) {  // lo ring below hi ring
    for (int j = 0; j < na; ++j) {
      const std::uint32_t a = lo + j, b = lo + (j + 1) % na, c = hi + (j + 1) % na, d = hi + j;
      if (outward) {
        m.faces.push_back({a, b, c});
        m.faces.push_back({a, c, d});
      } else {
        m.faces.push_back({a, c, b});
        m.faces.push_back({a, d, c});
      }
    }
  };
  auto cap = [&](std::uint32_t ring_first, double z, bool outward) {  // a fan to a point on the axis
    const auto apex = static_cast<std::uint32_t>(m.positions.size());
    m.positions.emplace_back(0.0f, 0.0f, static_cast<float>(z));
    for (int j = 0; j < na; ++j) {
      const std::uint32_t a = ring_first + j, b = ring_first + (j + 1) % na;
      if (outward) m.faces.push_back({a, b, apex});
      else m.faces.push_back({a, apex, b});
    }
  };
  const double L = shape.length_mm;
  // Outer rows graded towards the apex (z = L (1 - (1 - t)^2)), the last one just below the tip.
  std::vector<std::uint32_t> outer;
  for (int k = 0; k < rows; ++k) {
    const double t = static_cast<double>(k) / rows, z = L * (1 - (1 - t) * (1 - t));
    outer.push_back(ring(shape.radius_at(z), z));
  }
  for (int k = 0; k + 1 < rows; ++k) band(outer[static_cast<std::size_t>(k)], outer[static_cast<std::size_t>(k) + 1], true);
  cap(outer.back(), L, true);
  // Inner rows: the same profile points offset inward, while off the axis.
  std::vector<std::uint32_t> inner;
  double zi_last = 0, ri_last = 0, zi_tip = 0;
  for (int k = 0; k < rows; ++k) {
    const double t = static_cast<double>(k) / rows, z = L * (1 - (1 - t) * (1 - t));
    const Eigen::Vector3d n = shape.normal_at(Eigen::Vector3d(shape.radius_at(z), 0, z));
    const double ri = shape.radius_at(z) - wall * n.x(), zi = z - wall * n.z();
    if (ri <= 0) {  // where the offset crosses the axis
      zi_tip = zi_last + (zi - zi_last) * ri_last / (ri_last - ri);
      break;
    }
    inner.push_back(ring(ri, zi));
    zi_last = zi, ri_last = ri, zi_tip = zi + ri;
  }
  for (std::size_t k = 0; k + 1 < inner.size(); ++k) band(inner[k], inner[k + 1], false);
  cap(inner.back(), zi_tip, false);
  // The rim face: from the inner ring to the outer one at z = 0, facing down.
  for (int j = 0; j < na; ++j) {
    const std::uint32_t a = inner[0] + j, b = inner[0] + (j + 1) % na, c = outer[0] + (j + 1) % na, d = outer[0] + j;
    m.faces.push_back({a, c, b});
    m.faces.push_back({a, d, c});
  }
  return m;
}

TEST(HollowCadMesh, AClosedSolidPlansItsOuterSkin) {
  // A nose cone like the issue's: a tangent ogive 1.15 m long, 10 mm wall, open base.
  RadomeShape shape;
  shape.kind = RadomeShapeKind::tangent_ogive;
  shape.length_mm = 1150;
  shape.diameter_mm = 700;
  const PointCloud mesh = hollow_mesh(shape, 10.0, 240, 256);
  ASSERT_GT(mesh.faces.size(), 200000u);
  test::TempDir dir;
  const std::filesystem::path stl = dir / "nose_cone.stl";
  write_stl(stl, mesh, Encoding::binary);
  ReadOptions ro;
  ro.sample.points = 300000;  // both skins: ~150 k on the outer one
  const PointCloud scan = read_cloud(stl, ro);
  const JobConfig job;
  const JobResult r = run_pipeline(scan, job, stl.string());
  ASSERT_TRUE(r.outer_skin.applied);
  EXPECT_NEAR(r.outer_skin.wall_mm, 10.0, 1.0);
  // The mesh is in the shape frame: the part frame must be it, up to the azimuth zero (scan X).
  const Eigen::Isometry3d shape_to_part = r.frame.scan_to_part;
  EXPECT_GT(shape_to_part.linear()(2, 2), std::cos(0.1 * kPi / 180));
  EXPECT_LT(std::abs(shape_to_part.translation().z()), 1.0);
  const OuterCheck c = check_outer(shape, shape_to_part, r, job);
  RecordProperty("true_coverage", std::to_string(c.cov.coverage));
  RecordProperty("worst_focus_mm", std::to_string(c.worst_mm));
  expect_on_the_outer_skin(c);

  // Through the CLI as a user runs it: exit 0 (gate passed), the outer skin reported.
  const auto cli = test::run_cli({"plan", stl.string(), "-o", (dir / "out").string(), "--sample-points", "300000"});
  EXPECT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_NE(cli.err.find("outer skin:"), std::string::npos) << cli.err;
  EXPECT_NE(cli.out.find("outer_skin"), std::string::npos) << cli.out;
  // plan.json says what was removed: the inner skin and rim, and the wall the mesh was made with.
  const auto j = nlohmann::json::parse(test::read_bytes(dir / "out/plan.json"));
  EXPECT_TRUE(j["outer_skin"]["applied"].get<bool>());
  EXPECT_GT(j["outer_skin"]["removed_inside"].get<std::size_t>(), 0u);
  EXPECT_NEAR(j["outer_skin"]["wall_mm"].get<double>(), 10.0, 1.0);
}

// The real wok (a TSDF mesh of a dome, one sheet, metres): its outer surface is planned, the head
// outside it for every laser-on target.
TEST(RealWok, PlansItsOuterSurface) {
  CLEANPATH_REQUIRE_SHARED(wok, "data/snp_wok/part_scan.ply");
  ReadOptions ro;
  ro.units = Units::m;
  const PointCloud scan = read_cloud(wok, ro);
  const JobConfig job;
  const JobResult r = run_pipeline(scan, job, wok.string());
  // One sheet: nothing removed in auto.
  EXPECT_FALSE(r.outer_skin.applied);
  EXPECT_EQ(r.part.size(), r.pre.cloud.size());
  // Every laser-on beam comes from outside the dome: the head farther from the base centre than its
  // focal point, and the beam pointing towards it (the dome is star-shaped from its base centre).
  std::size_t on = 0, inside = 0;
  for (const Target& t : r.plan.path.targets) {
    if (t.kind != TargetKind::clean || !t.laser) continue;
    ++on;
    if (t.position.norm() <= t.focus.norm() || t.tool_axis().dot(t.focus.normalized()) >= 0) ++inside;
  }
  EXPECT_GT(on, 500u);
  EXPECT_EQ(inside, 0u);
  EXPECT_GT(r.coverage.coverage_fraction, 0.9);
}

}  // namespace
}  // namespace cleanpath

namespace cleanpath {
namespace {

// The third case: a real scanned bowl made a closed, double-walled mesh, scaled to 1.3 m.
// Here: the real wok (TSDF mesh) scaled to 1.3 m across, with an inner skin 10 mm in along its
// vertex normals. The outer skin step must keep the outer skin and drop the inner one (judged by
// which skin each point of the preprocessed scan lies on).
TEST(RealWok, DoubleWalledAndScaledKeepsItsOuterSkin) {
  CLEANPATH_REQUIRE_SHARED(wok, "data/snp_wok/part_scan.ply");
  ReadOptions ro;
  ro.units = Units::m;
  ro.keep_mesh = true;
  PointCloud outer = read_cloud(wok, ro);
  ASSERT_TRUE(outer.is_mesh());
  outer.colors.clear();
  const Aabb box = bounding_box(outer);
  scale(outer, static_cast<float>(1300.0 / box.extent().head<2>().maxCoeff()));
  const Aabb big = bounding_box(outer);
  // Vertex normals (area-weighted face normals), turned away from the base centre (a dome).
  const Eigen::Vector3d c(0.5 * (big.min.x() + big.max.x()), 0.5 * (big.min.y() + big.max.y()), big.min.z());
  std::vector<Eigen::Vector3d> vn(outer.size(), Eigen::Vector3d::Zero());
  for (const Triangle& f : outer.faces) {
    const Eigen::Vector3d a = outer.positions[f[0]].cast<double>(), b = outer.positions[f[1]].cast<double>(),
                          e = outer.positions[f[2]].cast<double>();
    const Eigen::Vector3d n = (b - a).cross(e - a);
    for (const auto v : f) vn[v] += n;
  }
  constexpr double kWall = 10.0;
  const auto nv = static_cast<std::uint32_t>(outer.size());
  PointCloud inner;
  for (std::uint32_t v = 0; v < nv; ++v) {
    Eigen::Vector3d n = vn[v].norm() > 0 ? vn[v].normalized() : Eigen::Vector3d::UnitZ();
    if (n.dot(outer.positions[v].cast<double>() - c) < 0) n = -n;
    inner.positions.push_back((outer.positions[v].cast<double>() - kWall * n).cast<float>());
  }
  // The inner skin from 30 mm above the lowest rim point up: the ragged TSDF rim's vertex normals
  // would otherwise push the inner skin out below the outer one (no real shell does that; a real
  // one's rim face closes the wall there).
  const float z_cut = big.min.z() + 30.0f;
  for (const Triangle& f : outer.faces)
    if (inner.positions[f[0]].z() >= z_cut && inner.positions[f[1]].z() >= z_cut && inner.positions[f[2]].z() >= z_cut)
      inner.faces.push_back({f[0], f[2], f[1]});
  PointCloud solid = outer;
  solid.positions.insert(solid.positions.end(), inner.positions.begin(), inner.positions.end());
  for (const Triangle& f : inner.faces) solid.faces.push_back({f[0] + nv, f[1] + nv, f[2] + nv});
  MeshSampleParams sp;
  sp.points = 240000;
  const PointCloud scan = sample_mesh(solid, sp);
  const JobConfig job;
  const PreprocessResult pre = preprocess(scan, job.preprocess);
  const OuterSkinResult r = extract_outer_skin(pre.cloud, job.outer_skin, job.align);
  ASSERT_TRUE(r.applied);
  ASSERT_TRUE(r.second_sheet);
  // (The inner skin is offset along vertex normals of a 2.8 cm lattice: the gap is 10 mm where the
  // mesh is smooth, less where its normals tilt between lattice rows.)
  EXPECT_NEAR(r.wall_mm, kWall, 2.0);
  // Which skin each point is on: the nearer of the two, densely sampled (~1 mm apart).
  MeshSampleParams dp;
  dp.density_per_mm2 = 1.0;
  PointCloud so = sample_mesh(outer, dp), si = sample_mesh(inner, dp);
  so.normals.clear(), si.normals.clear();
  const NeighbourIndex io(so), ii(si);
  auto on_inner = [&](const Eigen::Vector3f& p) {
    const Eigen::Vector3d q = p.cast<double>();
    return ii.knn(q, 1).front().dist2 < io.knn(q, 1).front().dist2;
  };
  std::size_t n_out = 0, n_in = 0, kept_out = 0, kept_in = 0;
  for (const auto& p : pre.cloud.positions) (on_inner(p) ? n_in : n_out)++;
  for (const auto& p : r.cloud.positions) (on_inner(p) ? kept_in : kept_out)++;
  RecordProperty("kept", fmt::format("outer {}/{}, inner {}/{}, wall {:.2f} mm", kept_out, n_out, kept_in, n_in, r.wall_mm));
  // (Measured: 99.3 % of the outer points kept, 0.15-0.2 % of the inner ones, wall 10.3 mm.)
  EXPECT_LE(kept_in, n_in / 100);
  EXPECT_GE(kept_out, 0.98 * static_cast<double>(n_out));

  // The whole job: the axis is the wok's (+z in its file, within the 2 deg test_align allows for how
  // level it stood), and the laser-on focal points lie on the outer skin, not the inner one. (Not
  // within the depth of focus everywhere: the single-sheet wok at this scale is 2-3 mm from a
  // surface of revolution, and its ragged rim bends the model, DEVELOPERS.md known problems.)
  const JobResult jr = run_pipeline(scan, job, "wok x2.8, double walled");
  EXPECT_TRUE(jr.outer_skin.applied);
  EXPECT_GT(jr.frame.axis_scan.z(), std::cos(2 * kPi / 180)) << jr.frame.axis_scan.transpose();
  std::size_t on = 0, nearer_inner = 0;
  const Eigen::Isometry3d part_to_scan = jr.frame.scan_to_part.inverse();
  for (const Target& t : jr.plan.path.targets) {
    if (t.kind != TargetKind::clean || !t.laser) continue;
    ++on;
    const Eigen::Vector3d q = part_to_scan * t.focus;
    nearer_inner += ii.knn(q, 1).front().dist2 < io.knn(q, 1).front().dist2;
  }
  RecordProperty("plan", fmt::format("{} laser-on, {} nearer the inner skin, coverage {:.4f} of the measured, {:.4f} of the part",
                                     on, nearer_inner, jr.coverage.coverage_fraction, jr.coverage.part_coverage_fraction));
  EXPECT_GT(on, 1000u);
  EXPECT_LE(nearer_inner, on / 100);
  EXPECT_GT(jr.coverage.part_coverage_fraction, 0.9);
}

}  // namespace
}  // namespace cleanpath
