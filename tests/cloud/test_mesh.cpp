// Meshes: STL (ASCII, binary, "solid"-prefixed binary, welding, truncation), OBJ (every face
// reference form, negative indices, polygons), and area-uniform sampling checked against geometry
// (points on their triangles, counts per triangle against binomial statistics, sphere normals).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "cleanpath/cloud/io.hpp"
#include "cleanpath/core/error.hpp"
#include "cleanpath/core/parallel.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;
namespace fs = std::filesystem;

namespace {

/// An axis-aligned cube [0, s]^3 with outward (right-hand) winding: 8 vertices, 12 faces.
PointCloud cube(float s) {
  PointCloud m;
  for (int i = 0; i < 8; ++i) m.positions.emplace_back(i & 1 ? s : 0.f, i & 2 ? s : 0.f, i & 4 ? s : 0.f);
  m.faces = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
             {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

double face_area(const PointCloud& m, const Triangle& f) {
  const Eigen::Vector3d a = m.positions[f[0]].cast<double>();
  return 0.5 * (m.positions[f[1]].cast<double>() - a).cross(m.positions[f[2]].cast<double>() - a).norm();
}

double mesh_area(const PointCloud& m) {
  double s = 0;
  for (const auto& f : m.faces) s += face_area(m, f);
  return s;
}

/// Distance from p to triangle abc (closest point by region tests, Ericson, RTCD 5.1.5).
double point_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + ab * (d1 / (d1 - d3)))).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + ac * (d2 / (d2 - d6)))).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (p - (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))))).norm();
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

double distance_to_mesh(const PointCloud& m, const Eigen::Vector3f& p) {
  double best = 1e300;
  for (const auto& f : m.faces)
    best = std::min(best, point_triangle_distance(p.cast<double>(), m.positions[f[0]].cast<double>(),
                                                  m.positions[f[1]].cast<double>(),
                                                  m.positions[f[2]].cast<double>()));
  return best;
}

/// True when p is within `tol` of some triangle (a per-face box test first, for big meshes).
bool on_mesh(const PointCloud& m, const Eigen::Vector3f& p, double tol) {
  const Eigen::Vector3f t = Eigen::Vector3f::Constant(static_cast<float>(tol));
  for (const auto& f : m.faces) {
    const Eigen::Vector3f& a = m.positions[f[0]];
    const Eigen::Vector3f& b = m.positions[f[1]];
    const Eigen::Vector3f& c = m.positions[f[2]];
    const Eigen::Vector3f lo = a.cwiseMin(b).cwiseMin(c) - t, hi = a.cwiseMax(b).cwiseMax(c) + t;
    if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
    if (point_triangle_distance(p.cast<double>(), a.cast<double>(), b.cast<double>(), c.cast<double>()) < tol)
      return true;
  }
  return false;
}

/// Icosphere of radius r, `levels` times subdivided, outward winding.
PointCloud icosphere(double r, int levels) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Triangle> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                             {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const auto id = static_cast<std::uint32_t>(v.size() - 1);
      mid[key] = id;
      return id;
    };
    std::vector<Triangle> g;
    for (const auto& tri : f) {
      const auto a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
      g.push_back({tri[0], a, c});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c, b});
      g.push_back({a, b, c});
    }
    f = std::move(g);
  }
  PointCloud m;
  for (const auto& p : v) m.positions.push_back((p * r).cast<float>());
  m.faces = f;
  return m;
}

/// The set of faces as (position, position, position) rotated so the smallest comes first:
/// compares meshes independently of vertex numbering, keeping the winding.
std::set<std::array<std::array<float, 3>, 3>> face_set(const PointCloud& m) {
  std::set<std::array<std::array<float, 3>, 3>> s;
  for (const auto& f : m.faces) {
    std::array<std::array<float, 3>, 3> t;
    for (int k = 0; k < 3; ++k) t[k] = {m.positions[f[k]].x(), m.positions[f[k]].y(), m.positions[f[k]].z()};
    const auto first = std::min_element(t.begin(), t.end());
    std::rotate(t.begin(), first, t.end());
    s.insert(t);
  }
  return s;
}

Error error_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "no error";
  return Error("none");
}

std::string cube_ascii_stl() {
  const PointCloud c = cube(10.0f);
  std::string s = "solid cube\n";
  for (const auto& f : c.faces) {
    s += " facet normal 0 0 0\n  outer loop\n";
    for (auto v : f)
      s += "   vertex " + std::to_string(c.positions[v].x()) + " " + std::to_string(c.positions[v].y()) + " " +
           std::to_string(c.positions[v].z()) + "\n";
    s += "  endloop\n endfacet\n";
  }
  return s + "endsolid cube\n";
}

}  // namespace

// ---- STL ------------------------------------------------------------------------------------

TEST(Stl, AsciiCubeIsWeldedToEightVerticesAndTwelveFaces) {
  test::TempDir dir;
  test::write_bytes(dir / "cube.stl", cube_ascii_stl());
  ReadReport rep;
  const PointCloud m = read_stl(dir / "cube.stl", &rep);
  EXPECT_EQ(m.size(), 8u);
  EXPECT_EQ(m.faces.size(), 12u);
  EXPECT_TRUE(m.consistent());
  EXPECT_EQ(rep.format, "stl ascii");
  EXPECT_EQ(rep.faces_in_file, 12u);
  EXPECT_EQ(face_set(m), face_set(cube(10.0f)));
  EXPECT_NEAR(mesh_area(m), 600.0, 1e-9);
}

TEST(Stl, AsciiAndBinaryRoundTrip) {
  test::TempDir dir;
  const PointCloud c = icosphere(50.0, 2);
  for (Encoding e : {Encoding::ascii, Encoding::binary}) {
    const fs::path p = dir / "s.stl";
    write_stl(p, c, e);
    ReadReport rep;
    const PointCloud r = read_stl(p, &rep);
    EXPECT_EQ(rep.format, e == Encoding::ascii ? "stl ascii" : "stl binary");
    EXPECT_EQ(r.size(), c.size());
    EXPECT_EQ(r.faces.size(), c.faces.size());
    EXPECT_EQ(face_set(r), face_set(c));
    if (e == Encoding::binary) {
      EXPECT_EQ(fs::file_size(p), 84u + 50u * c.faces.size());
    }
  }
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"s.stl"});
}

TEST(Stl, BinaryWhoseHeaderStartsWithSolid) {
  test::TempDir dir;
  write_stl(dir / "b.stl", cube(10.0f), Encoding::binary);
  std::string bytes = test::read_bytes(dir / "b.stl");
  const std::string head = "solid exported by a CAD tool that writes this in binary files";
  std::copy(head.begin(), head.end(), bytes.begin());
  test::write_bytes(dir / "solid.stl", bytes);
  ReadReport rep;
  const PointCloud m = read_stl(dir / "solid.stl", &rep);
  EXPECT_EQ(rep.format, "stl binary");
  EXPECT_EQ(m.size(), 8u);
  EXPECT_EQ(m.faces.size(), 12u);
}

TEST(Stl, TruncatedAndBadFilesAreErrors) {
  test::TempDir dir;
  write_stl(dir / "b.stl", cube(10.0f), Encoding::binary);
  const std::string bytes = test::read_bytes(dir / "b.stl");
  test::write_bytes(dir / "cut.stl", bytes.substr(0, bytes.size() - 7));
  Error e = error_of([&] { read_stl(dir / "cut.stl"); });
  EXPECT_NE(std::string(e.what()).find("cut.stl"), std::string::npos);
  EXPECT_NE(e.message().find("12 triangles"), std::string::npos) << e.what();
  EXPECT_EQ(e.location().kind, Location::Kind::byte);

  // A "solid"-prefixed binary that is truncated is still reported as a binary size mismatch.
  std::string solid = bytes.substr(0, bytes.size() - 50);
  std::copy_n("solid x", 7, solid.begin());
  test::write_bytes(dir / "cut2.stl", solid);
  e = error_of([&] { read_stl(dir / "cut2.stl"); });
  EXPECT_NE(e.message().find("truncated"), std::string::npos) << e.what();

  // Header claiming 2^32-1 triangles in a tiny file: fails before allocating.
  std::string huge = bytes.substr(0, 200);
  huge[80] = huge[81] = huge[82] = huge[83] = '\xff';
  test::write_bytes(dir / "huge.stl", huge);
  e = error_of([&] { read_stl(dir / "huge.stl"); });
  EXPECT_NE(e.message().find("4294967295 triangles"), std::string::npos) << e.what();

  test::write_bytes(dir / "text.stl", std::string(200, 'v'));
  e = error_of([&] { read_stl(dir / "text.stl"); });
  EXPECT_NE(e.message().find("does not start with 'solid'"), std::string::npos) << e.what();

  test::write_bytes(dir / "tiny.stl", "abc");
  e = error_of([&] { read_stl(dir / "tiny.stl"); });
  EXPECT_NE(e.message().find("not an STL"), std::string::npos) << e.what();

  // ASCII cut in the middle of a facet, and a bad number: errors at the line.
  const std::string ascii = cube_ascii_stl();
  const std::size_t cut_at = ascii.find("vertex", ascii.find("facet", 200));
  test::write_bytes(dir / "cuta.stl", ascii.substr(0, cut_at + 10));
  e = error_of([&] { read_stl(dir / "cuta.stl"); });
  EXPECT_EQ(e.location().kind, Location::Kind::line);
  EXPECT_NE(e.message().find("end of file"), std::string::npos) << e.what();

  std::string badnum = ascii;
  badnum.replace(badnum.find("vertex") + 7, 1, "q");  // line 4: "   vertex q..."
  test::write_bytes(dir / "badnum.stl", badnum);
  e = error_of([&] { read_stl(dir / "badnum.stl"); });
  EXPECT_EQ(e.location().value, 4u) << e.what();
  EXPECT_NE(e.message().find("bad number"), std::string::npos) << e.what();

  test::write_bytes(dir / "noend.stl", ascii.substr(0, ascii.find("endsolid")));
  e = error_of([&] { read_stl(dir / "noend.stl"); });
  EXPECT_NE(e.message().find("endsolid"), std::string::npos) << e.what();

  PointCloud points;
  points.positions = {{1, 2, 3}};
  e = error_of([&] { write_stl(dir / "pts.stl", points, Encoding::binary); });
  EXPECT_NE(e.message().find("no faces"), std::string::npos) << e.what();
}

// ---- OBJ ------------------------------------------------------------------------------------

TEST(Obj, EveryFaceReferenceFormNegativeIndicesAndPolygons) {
  test::TempDir dir;
  const std::string obj =
      "# test\nmtllib x.mtl\no thing\n"
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n"
      "g a\ns off\nusemtl m\n"
      "f 1 2 3\n"             // v
      "f 1/1 3/3 4/2\n"       // v/vt
      "f 1//1 2//1 3//1\n"    // v//vn
      "f 1/1/1 2/2/1 3/3/1\n" // v/vt/vn
      "f -4 -3 -2 -1\n"       // negative, quad -> 2 triangles
      "v 2 0 0\nv 2 1 0\n"
      "f -6 -2 -1 3 4\n";     // pentagon -> 3 triangles, mixed
  test::write_bytes(dir / "a.obj", obj);
  ReadReport rep;
  const PointCloud m = read_obj(dir / "a.obj", &rep);
  EXPECT_EQ(m.size(), 6u);
  ASSERT_EQ(m.faces.size(), 9u);
  EXPECT_EQ(m.faces[0], (Triangle{0, 1, 2}));
  EXPECT_EQ(m.faces[1], (Triangle{0, 2, 3}));
  EXPECT_EQ(m.faces[2], (Triangle{0, 1, 2}));
  EXPECT_EQ(m.faces[3], (Triangle{0, 1, 2}));
  EXPECT_EQ(m.faces[4], (Triangle{0, 1, 2}));
  EXPECT_EQ(m.faces[5], (Triangle{0, 2, 3}));
  EXPECT_EQ(m.faces[6], (Triangle{0, 4, 5}));
  EXPECT_EQ(m.faces[7], (Triangle{0, 5, 2}));
  EXPECT_EQ(m.faces[8], (Triangle{0, 2, 3}));
  EXPECT_EQ(rep.format, "obj");
  EXPECT_EQ(rep.faces_in_file, 9u);
  EXPECT_FALSE(m.has_colors());
}

TEST(Obj, VertexColoursAndRoundTrip) {
  test::TempDir dir;
  test::write_bytes(dir / "c.obj", "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n");
  const PointCloud m = read_obj(dir / "c.obj");
  ASSERT_TRUE(m.has_colors());
  EXPECT_EQ(m.colors[0], (Rgb{255, 0, 0}));
  EXPECT_EQ(m.colors[2], (Rgb{0, 0, 255}));

  PointCloud s = icosphere(20.0, 1);
  for (std::size_t i = 0; i < s.size(); ++i)
    s.colors.push_back(Rgb{static_cast<std::uint8_t>(i * 11), static_cast<std::uint8_t>(i * 3), 200});
  write_obj(dir / "s.obj", s);
  const PointCloud r = read_obj(dir / "s.obj");
  EXPECT_EQ(r.positions, s.positions);
  EXPECT_EQ(r.faces, s.faces);
  EXPECT_EQ(r.colors, s.colors);
}

TEST(Obj, BadReferencesAreErrorsAtTheirLine) {
  test::TempDir dir;
  auto err = [&](const std::string& body) {
    test::write_bytes(dir / "bad.obj", body);
    const Error e = error_of([&] { read_obj(dir / "bad.obj"); });
    EXPECT_NE(std::string(e.what()).find("bad.obj"), std::string::npos);
    return e;
  };
  Error e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\n");
  EXPECT_EQ(e.location().value, 5u);
  EXPECT_NE(e.message().find("vertex 4"), std::string::npos) << e.what();
  e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
  EXPECT_EQ(e.location().value, 4u);
  e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 -1 -2\n");
  EXPECT_EQ(e.location().value, 4u);
  e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n");
  EXPECT_NE(e.message().find("need at least 3"), std::string::npos) << e.what();
  e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/a 2 3\n");
  EXPECT_NE(e.message().find("bad vertex reference"), std::string::npos) << e.what();
  e = err("v 0 0 0\nv 1 zero 0\n");
  EXPECT_EQ(e.location().value, 2u);
  EXPECT_NE(e.message().find("bad number"), std::string::npos) << e.what();
  e = err("v 0 0\n");
  EXPECT_EQ(e.location().value, 1u);
}

// ---- Sampling -------------------------------------------------------------------------------

namespace {
/// Four separate triangles of areas 1, 4, 9 and 50 mm² (plus a degenerate one), each at its own
/// x offset so a sample's triangle is known from its x.
PointCloud separate_triangles() {
  PointCloud m;
  const double sides[] = {1, 2, 3, 10};
  for (int t = 0; t < 4; ++t) {
    const float x0 = 100.0f * static_cast<float>(t), s = static_cast<float>(std::sqrt(2.0) * sides[t]);
    const auto b = static_cast<std::uint32_t>(m.positions.size());
    m.positions.emplace_back(x0, 0.f, 5.f);
    m.positions.emplace_back(x0 + s, 0.f, 5.f);
    m.positions.emplace_back(x0, s, 5.f + 0.5f * s);  // tilted plane, area = s*s*sqrt(1.25)/2
    m.faces.push_back({b, b + 1, b + 2});
  }
  // A zero-area (collinear) triangle at x = 500: must never be sampled.
  const auto b = static_cast<std::uint32_t>(m.positions.size());
  m.positions.emplace_back(500.f, 0.f, 0.f);
  m.positions.emplace_back(501.f, 1.f, 1.f);
  m.positions.emplace_back(502.f, 2.f, 2.f);
  m.faces.push_back({b, b + 1, b + 2});
  return m;
}
}  // namespace

TEST(Sample, SamplesLieOnTheirTrianglesWithFaceNormals) {
  const PointCloud m = separate_triangles();
  MeshSampleParams p;
  p.points = 4000;
  const PointCloud s = sample_mesh(m, p);
  ASSERT_EQ(s.size(), 4000u);
  ASSERT_TRUE(s.has_normals());
  EXPECT_FALSE(s.is_mesh());
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto t = static_cast<std::size_t>(std::floor(s.positions[i].x() / 100.0f + 1e-3f));
    ASSERT_LT(t, 4u) << "sample " << i << " on the degenerate triangle";
    const auto& f = m.faces[t];
    const double d = point_triangle_distance(s.positions[i].cast<double>(), m.positions[f[0]].cast<double>(),
                                             m.positions[f[1]].cast<double>(), m.positions[f[2]].cast<double>());
    ASSERT_LT(d, 1e-4) << "sample " << i;
    // Face normal (b-a) x (c-a) of this tilted plane: (0, -0.5, 1)/|.| (right-hand winding).
    const Eigen::Vector3f n = Eigen::Vector3f(0.f, -0.5f, 1.f).normalized();
    ASSERT_NEAR(s.normals[i].dot(n), 1.0f, 1e-6f);
  }
}

TEST(Sample, CountsPerTriangleFollowTheAreas) {
  const PointCloud m = separate_triangles();
  MeshSampleParams p;
  p.points = 200000;
  p.seed = 12345;
  const PointCloud s = sample_mesh(m, p);
  std::vector<double> count(5, 0.0);
  for (const auto& q : s.positions) count[static_cast<std::size_t>(std::floor(q.x() / 100.0f + 1e-3f))] += 1;
  double total = 0;
  for (int t = 0; t < 4; ++t) total += face_area(m, m.faces[t]);
  EXPECT_EQ(count[4], 0.0);
  const double n = static_cast<double>(s.size());
  double chi2 = 0;
  for (int t = 0; t < 4; ++t) {
    const double prob = face_area(m, m.faces[t]) / total;
    const double sigma = std::sqrt(n * prob * (1 - prob));  // binomial
    EXPECT_LT(std::abs(count[t] - n * prob), 5 * sigma) << "triangle " << t;
    chi2 += (count[t] - n * prob) * (count[t] - n * prob) / (n * prob);
  }
  // 3 degrees of freedom: P(chi2 > 21.1) = 1e-4.
  EXPECT_LT(chi2, 21.1);
}

TEST(Sample, UniformWithinATriangle) {
  // Split one triangle by its medians' centroid into 3 equal-area parts: counts must be equal.
  PointCloud m;
  m.positions = {{0, 0, 0}, {30, 0, 0}, {0, 30, 0}};
  m.faces = {{0, 1, 2}};
  MeshSampleParams p;
  p.points = 90000;
  const PointCloud s = sample_mesh(m, p);
  double c[3] = {0, 0, 0};
  for (const auto& q : s.positions) {
    // The region where barycentric l_k is the smallest is the triangle (centroid, other two
    // vertices): area 1/3 each.
    const double l1 = q.x() / 30.0, l2 = q.y() / 30.0, l0 = 1 - l1 - l2;
    c[l0 <= l1 && l0 <= l2 ? 0 : (l1 <= l2 ? 1 : 2)] += 1;
  }
  const double sigma = std::sqrt(90000.0 * (1.0 / 3) * (2.0 / 3));
  for (double k : c) EXPECT_LT(std::abs(k - 30000.0), 5 * sigma);
}

TEST(Sample, SphereNormalsAreRadial) {
  const PointCloud m = icosphere(1.0, 4);  // 5120 faces
  // Bound from the mesh itself: the largest angle between a face normal and a vertex's radial.
  double bound = 0;
  for (const auto& f : m.faces) {
    const Eigen::Vector3d a = m.positions[f[0]].cast<double>();
    const Eigen::Vector3d n =
        (m.positions[f[1]].cast<double>() - a).cross(m.positions[f[2]].cast<double>() - a).normalized();
    for (auto v : f)
      bound = std::max(bound, std::acos(std::min(1.0, n.dot(m.positions[v].cast<double>().normalized()))));
  }
  bound *= 180.0 / M_PI;
  ASSERT_LT(bound, 3.0);
  MeshSampleParams p;
  p.points = 20000;
  const PointCloud s = sample_mesh(m, p);
  ASSERT_EQ(s.size(), 20000u);
  double worst = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double c = s.normals[i].cast<double>().dot(s.positions[i].cast<double>().normalized());
    worst = std::max(worst, std::acos(std::min(1.0, c)) * 180.0 / M_PI);
    // Inside the unit sphere, outside the inscribed polyhedron's minimal radius.
    ASSERT_LE(s.positions[i].norm(), 1.0f + 1e-6f);
    ASSERT_GT(s.positions[i].norm(), 0.99f);
  }
  EXPECT_LE(worst, bound + 1e-3);
  EXPECT_GT(worst, 0.5 * bound);  // the samples reach near the face corners
  // A few samples are on the mesh to float precision.
  for (std::size_t i = 0; i < 50; ++i) EXPECT_LT(distance_to_mesh(m, s.positions[i]), 1e-6);
}

TEST(Sample, CountFromDensityDefaultOnePerSquareMm) {
  PointCloud sq;
  sq.positions = {{0, 0, 0}, {100, 0, 0}, {100, 100, 0}, {0, 100, 0}};
  sq.faces = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(sample_mesh(sq, {}).size(), 10000u);  // 1 per mm² over 10^4 mm²
  MeshSampleParams p;
  p.density_per_mm2 = 0.25;
  EXPECT_EQ(sample_mesh(sq, p).size(), 2500u);
  p.points = 77;  // density wins when both are set
  EXPECT_EQ(sample_mesh(sq, p).size(), 2500u);
  p.density_per_mm2 = 0;
  EXPECT_EQ(sample_mesh(sq, p).size(), 77u);
}

TEST(Sample, DeterministicForASeedAndAnyThreadCount) {
  const PointCloud m = icosphere(100.0, 3);
  MeshSampleParams p;
  p.points = 100000;
  p.seed = 99;
  set_thread_count(1);
  const PointCloud a = sample_mesh(m, p);
  set_thread_count(0);
  const PointCloud b = sample_mesh(m, p);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.normals, b.normals);
  p.seed = 100;
  const PointCloud c = sample_mesh(m, p);
  EXPECT_NE(a.positions, c.positions);
}

TEST(Sample, ColoursAreInterpolated) {
  PointCloud m;
  m.positions = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}};
  m.colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}};
  m.faces = {{0, 1, 2}};
  MeshSampleParams p;
  p.points = 2000;
  const PointCloud s = sample_mesh(m, p);
  ASSERT_TRUE(s.has_colors());
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double w1 = s.positions[i].x() / 10.0, w2 = s.positions[i].y() / 10.0, w0 = 1 - w1 - w2;
    ASSERT_NEAR(s.colors[i].r, 255 * w0, 1.0) << i;
    ASSERT_NEAR(s.colors[i].g, 255 * w1, 1.0) << i;
    ASSERT_NEAR(s.colors[i].b, 255 * w2, 1.0) << i;
  }
}

TEST(Sample, BadMeshesAreErrors) {
  PointCloud flat;
  flat.positions = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}};
  flat.faces = {{0, 1, 2}, {0, 0, 1}};
  Error e = error_of([&] { sample_mesh(flat, {}); });
  EXPECT_NE(e.message().find("zero total area"), std::string::npos) << e.what();
  PointCloud none;
  none.positions = {{0, 0, 0}};
  e = error_of([&] { sample_mesh(none, {}); });
  EXPECT_NE(e.message().find("no faces"), std::string::npos) << e.what();
  PointCloud tiny = cube(0.01f);  // 6e-4 mm² at 1 per mm²: no points
  e = error_of([&] { sample_mesh(tiny, {}); });
  EXPECT_NE(e.message().find("no points"), std::string::npos) << e.what();
  MeshSampleParams p;
  p.density_per_mm2 = 1e12;
  e = error_of([&] { sample_mesh(cube(10.0f), p); });
  EXPECT_NE(e.message().find("at most"), std::string::npos) << e.what();
}

TEST(Sample, ReadCloudSamplesAnStlInMillimetres) {
  test::TempDir dir;
  write_stl(dir / "c.stl", cube(20.0f), Encoding::binary);  // in cm, say: 20 units
  ReadOptions ro;
  ro.units = Units::in;
  ro.sample.density_per_mm2 = 0.01;
  ReadReport rep;
  const PointCloud s = read_cloud(dir / "c.stl", ro, &rep);
  EXPECT_TRUE(rep.sampled_from_mesh);
  const double area_mm2 = 6 * std::pow(20 * 25.4, 2);
  EXPECT_EQ(s.size(), static_cast<std::size_t>(std::llround(0.01 * area_mm2)));
  const Aabb box = bounding_box(s);
  EXPECT_NEAR(box.max.maxCoeff(), 20 * 25.4, 1.0);
}

// ---- Real third-party meshes (PLY) ------------------------------------------------------------

namespace {
void check_real_mesh(const fs::path& path, double min_m2, double max_m2) {
  ReadOptions keep;
  keep.units = Units::m;
  keep.keep_mesh = true;
  const PointCloud mesh = read_cloud(path, keep);
  ASSERT_TRUE(mesh.is_mesh());
  const double area = mesh_area(mesh);  // mm²
  EXPECT_GT(area, min_m2 * 1e6);
  EXPECT_LT(area, max_m2 * 1e6);

  ReadOptions ro;
  ro.units = Units::m;
  ro.sample.density_per_mm2 = 0.02;  // 1 point per 50 mm²
  ReadReport rep;
  const PointCloud s = read_cloud(path, ro, &rep);
  EXPECT_TRUE(rep.sampled_from_mesh);
  EXPECT_EQ(s.size(), static_cast<std::size_t>(std::llround(0.02 * area)));
  // Samples are on the mesh (float precision at ~500 mm coordinates is ~3e-5 mm).
  for (std::size_t i = 0; i < s.size(); i += s.size() / 25) EXPECT_TRUE(on_mesh(mesh, s.positions[i], 1e-3)) << i;
  std::printf("%s: %zu faces, area %.4f m^2, %zu samples at 0.02 per mm^2\n", path.filename().c_str(),
              mesh.faces.size(), area * 1e-6, s.size());

  // The same through the CLI, as a user would: --units m --sample-density, on two threads.
  test::TempDir out;
  const auto r = test::run_cli({"--threads", "2", "convert", path.string(), (out / "s.xyz").string(), "--units",
                                "m", "--sample-density", "0.02"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const PointCloud cli = read_text(out / "s.xyz");
  EXPECT_EQ(cli.positions, s.positions);  // same seed, same points, whatever the thread count
}
}  // namespace

TEST(SampleReal, WokScan) {
  CLEANPATH_REQUIRE_SHARED(p, "data/snp_wok/part_scan.ply");
  // A dome 0.46 x 0.47 x 0.14 m: more than its footprint disc (~0.17 m²), less than a hemisphere
  // of radius 0.33 m (0.68 m²).
  check_real_mesh(p, 0.15, 0.68);
}

TEST(SampleReal, NoetherPanel) {
  CLEANPATH_REQUIRE_SHARED(p, "data/noether/raw_mesh.ply");
  // A curved panel 1.28 x 0.56 m with a large hole: below its bounding rectangle curved up by the
  // 0.21 m depth (about 1.3 x 0.6 = 0.78 m²), above a quarter of it.
  check_real_mesh(p, 0.18, 0.9);
}

// ---- CLI ------------------------------------------------------------------------------------

TEST(MeshCli, InfoAndConvertSampleAnStl) {
  test::TempDir dir;
  write_stl(dir / "mesh.stl", cube(10.0f), Encoding::binary);
  const auto info = test::run_cli({"info", (dir / "mesh.stl").string(), "--sample-points", "1000"});
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find("stl binary"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("faces           12"), std::string::npos) << info.out;

  const auto conv = test::run_cli(
      {"convert", (dir / "mesh.stl").string(), (dir / "out.xyz").string(), "--sample-points", "1000"});
  ASSERT_EQ(conv.exit_code, 0) << conv.err;
  const PointCloud s = read_text(dir / "out.xyz");
  EXPECT_EQ(s.size(), 1000u);
  EXPECT_TRUE(s.has_normals());
  for (const auto& q : s.positions) ASSERT_LT(distance_to_mesh(cube(10.0f), q), 1e-4);
}

TEST(MeshCli, TruncatedStlExitsTwoAndLeavesNothing) {
  test::TempDir dir, out;
  write_stl(dir / "m.stl", cube(10.0f), Encoding::binary);
  const std::string b = test::read_bytes(dir / "m.stl");
  test::write_bytes(dir / "cut.stl", b.substr(0, b.size() - 20));
  const auto r = test::run_cli({"convert", (dir / "cut.stl").string(), (out / "o.xyz").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err.rfind("cleanpath: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("cut.stl"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(at byte 80)"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_TRUE(out.entries().empty());
}
