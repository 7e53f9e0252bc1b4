#pragma once
// The ground-truth oracle for coverage (tests and bench/true_coverage): area-uniform samples of the
// simulator's TRUE surface (cloud/synth.hpp sample_shape) in a plan's part frame, and the coverage
// the product's own footprint model (verify/coverage.hpp footprint_counts) gives on them. Nothing
// here uses the scan or the surface model except `measured`, which asks the model's support map
// which true samples the scan saw (so that one-sided scans are judged on what was scanned).
#include <cmath>
#include <vector>

#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "cleanpath/verify/coverage.hpp"

namespace cleanpath::test {

struct TrueSamples {
  PointCloud cloud;          ///< positions + true unit normals (part frame)
  std::vector<double> area;  ///< mm² each stands for
  std::vector<double> z;     ///< height along the TRUE axis from the base (shape frame), mm
};

inline TrueSamples true_samples(const RadomeShape& shape, const Eigen::Isometry3d& shape_to_part, double step) {
  const ShapeSamples ss = sample_shape(shape, step);
  TrueSamples s;
  for (std::size_t i = 0; i < ss.positions.size(); ++i) {
    s.cloud.positions.push_back((shape_to_part * ss.positions[i]).cast<float>());
    s.cloud.normals.push_back((shape_to_part.linear() * ss.normals[i]).normalized().cast<float>());
    s.z.push_back(ss.positions[i].z());
  }
  s.area = ss.area_mm2;
  return s;
}

/// Coverage of the true surface by a plan: covered share of the measured true area, of the whole
/// true area, of the apex band (top 5 % of the true height, measured part), the share covered more
/// than once, and the area under a footprint but outside the depth of focus or the incidence limit.
struct TrueCoverage {
  double coverage = 0, part_coverage = 0, apex = 0, overlap = 0;
  double area_m2 = 0, measured_m2 = 0;
  double out_of_focus = 0;  ///< share of the measured area under a line (any depth/angle) yet not covered
  std::vector<std::uint16_t> count;  ///< per sample
};

inline TrueCoverage true_coverage(const TrueSamples& ts, const JobResult& r, const CoverageParams& cp, double height_mm) {
  const NeighbourIndex ti(ts.cloud);
  TrueCoverage out;
  out.count = footprint_counts(ts.cloud, ti, r.plan.path, cp);
  CoverageParams loose = cp;  // the same lines, any depth and angle: what only focus/incidence lost
  loose.focal_depth_mm = 0.5 * cp.line_mm;
  loose.max_incidence_rad = 3.14159265358979323846 / 2;
  const std::vector<std::uint16_t> under = footprint_counts(ts.cloud, ti, r.plan.path, loose);
  double meas = 0, cov = 0, all = 0, cov_all = 0, an = 0, ac = 0, over = 0, oof = 0;
  for (std::size_t i = 0; i < ts.area.size(); ++i) {
    const double a = ts.area[i];
    all += a;
    if (out.count[i]) cov_all += a;
    if (!r.model->measured(r.model->project(ts.cloud.positions[i].cast<double>()))) continue;
    meas += a;
    if (out.count[i]) cov += a;
    if (out.count[i] > 1) over += a;
    if (!out.count[i] && under[i]) oof += a;
    if (ts.z[i] >= 0.95 * height_mm) an += a, ac += out.count[i] ? a : 0.0;
  }
  out.coverage = meas > 0 ? cov / meas : 0;
  out.part_coverage = all > 0 ? cov_all / all : 0;
  out.apex = an > 0 ? ac / an : 0;
  out.overlap = meas > 0 ? over / meas : 0;
  out.out_of_focus = meas > 0 ? oof / meas : 0;
  out.area_m2 = all * 1e-6;
  out.measured_m2 = meas * 1e-6;
  return out;
}

}  // namespace cleanpath::test
