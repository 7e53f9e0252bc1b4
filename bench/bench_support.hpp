#pragma once
// What the measurement programs of bench/ share: the shapes they plan and the simulated scan of each.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "cleanpath/cloud/synth.hpp"

namespace cleanpath::bench {

struct Shape {
  const char* name;
  RadomeShapeKind kind;
  double length, diameter;
};

/// The six shapes of the true-coverage measurements, L/D 0.56 to 2.5.
inline std::vector<Shape> true_coverage_shapes() {
  return {
      {"dome 500x900 (L/D 0.56)", RadomeShapeKind::ellipsoid, 500, 900},
      {"ogive 1500x1000 (1.5)", RadomeShapeKind::tangent_ogive, 1500, 1000},
      {"paraboloid 1100x800 (1.4)", RadomeShapeKind::paraboloid, 1100, 800},
      {"cone 900x700 (1.3)", RadomeShapeKind::blunted_cone, 900, 700},
      {"von Karman 1600x900 (1.8)", RadomeShapeKind::von_karman, 1600, 900},
      {"ogive 2000x800 (2.5)", RadomeShapeKind::tangent_ogive, 2000, 800},
  };
}

/// A full scan of the shape in a random pose (the simulator's whole surface, no stations).
inline SynthParams scan_of(const Shape& c, std::size_t points, double noise_mm, std::uint64_t seed) {
  SynthParams sp;
  sp.shape.kind = c.kind;
  sp.shape.length_mm = c.length;
  sp.shape.diameter_mm = c.diameter;
  sp.points = points;
  sp.noise_mm = noise_mm;
  sp.pose = "random";
  sp.seed = seed;
  return sp;
}

}  // namespace cleanpath::bench
