#pragma once
// Coverage simulation (beyond the paper, which reports no coverage): where does the planned laser
// footprint land on the PART, and how well does each cleaning target sit?
//
// Everything is judged against the part's surface model (plan/surface_model.hpp), not against the
// scan points: the model is sampled uniformly by area (rows every ~spacing of meridian arc), each
// sample with the model's smooth normal and the area it stands for, so the covered fraction is a
// share of AREA and a scan's noise does not fail random points (the red speckle of per-point PCA
// normals). Fractions: coverage_fraction is the covered share of the MEASURED model area (what the
// scan saw, small holes bridged); part_coverage_fraction the covered share of the whole model,
// unscanned area included; unscanned_area_m2 says how much the scan did not see.
//
// Footprint model (plan/process.hpp). Continuous mode: between consecutive laser-on targets the galvo
// line of length h, along tool y (across the direction of travel), is swept along tool x; a surface
// point p is in the footprint of that move when it lies between where the line is at the two targets
// (the planes through their focal points normal to their travel axes: consecutive moves share one, so
// a curved ring leaves no wedge gaps inside its turns, as the continuously turning head does not),
// its across-track coordinate within +-h/2, its depth (p - f) . z from the focal plane within
// +-focal_depth (an f-theta lens focuses on a plane), and the surface normal at p is within
// max_incidence of the tool axis. The galvo's own scan angle (up to atan(h / 2L) = 9.5 deg at the
// line's ends for h = 100, L = 300) is not counted: it is part of the process, tuned on a flat test
// piece as the paper did (section 3); what the part's curvature adds to it is what is checked. Step
// mode: the h x w field (w along x) at each dwell target, same depth/incidence rule.
// A point's count is the number of distinct passes (layers; step mode: dwell targets) whose footprint
// contains it, so the seam of a closed ring is not counted twice.
//
// Target quality: for EVERY clean target, the standoff error is the signed distance of the focal
// point from the model (+ outside), the incidence the angle between the tool axis and the inward
// model normal, and `target_measured` whether the scan measured the surface under it. Nothing is
// "unmeasured and not judged": a target far from every scan point is judged against the model.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"
#include "cleanpath/plan/path.hpp"
#include "cleanpath/plan/surface_model.hpp"
#include "cleanpath/plan/process.hpp"
#include "cleanpath/preprocess/neighbours.hpp"

namespace cleanpath {

struct CoverageParams {
  CleaningMode mode = CleaningMode::continuous;
  double line_mm = 100;        ///< h: galvo line / field height (across travel)
  double field_w_mm = 100;     ///< w: step-mode field width (along travel)
  double focal_depth_mm = 2;   ///< laser.focal_depth_mm
  double max_incidence_rad = 10 * 3.14159265358979323846 / 180;  ///< laser.max_incidence_deg
  double focal_mm = 300;       ///< L
};

struct ErrorStats {
  double max = 0, rms = 0;
};

struct CoverageResult {
  SurfaceSamples samples;                 ///< the model's area samples the fractions are computed on
  std::vector<std::uint16_t> sample_count;  ///< per sample: passes covering it
  std::vector<std::uint16_t> count;   ///< per cloud point: the count of its nearest model sample (report colours)
  std::vector<float> standoff_mm;     ///< per cloud point: depth from the nearest covering footprint's focal plane (NaN if uncovered)
  double coverage_fraction = 0;       ///< covered share of the measured model area
  double part_coverage_fraction = 0;  ///< covered share of the whole model area (unscanned included)
  double overlap_fraction = 0;        ///< share of the measured area covered more than once
  double max_gap_mm = 0;              ///< 2 x the largest distance from an uncovered measured sample to a covered one
  double model_area_m2 = 0, measured_area_m2 = 0, unscanned_area_m2 = 0, covered_area_m2 = 0;
  ErrorStats standoff_error_mm;       ///< over clean targets: |focal point - model surface|
  ErrorStats incidence_deg;           ///< over clean targets
  std::size_t unmeasured_targets = 0;     ///< clean laser-on targets over unscanned surface
  std::vector<double> target_standoff_mm;  ///< per target, signed, + outside (NaN for non-clean targets)
  std::vector<double> target_incidence_deg;  ///< per target (NaN for non-clean targets)
  std::vector<std::uint8_t> target_measured;  ///< per target: the surface under its focal point was scanned
};

/// The azimuth range (degrees, begin in [0, 360), end > begin, end - begin <= 360) that holds every
/// marked bin of 360 one-degree bins: the complement of the longest run of unmarked ones.
std::pair<double, double> azimuth_range(const std::vector<char>& degree_bins);

/// A connected region of measured model surface no footprint covers (the coverage gate's list).
struct UncoveredPatch {
  double area_mm2 = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< area-weighted mean of its samples (part frame)
  double azimuth_begin_deg = 0, azimuth_end_deg = 0;  ///< end > begin (through 0 when end > 360)
  double z_min_mm = 0, z_max_mm = 0;
};
/// The uncovered measured samples of `coverage`, joined into patches (samples within 1.6 sample
/// spacings of each other), largest first (ties by position): every uncovered measured sample is in
/// exactly one patch, so their areas add up to (1 - coverage_fraction) of the measured area.
/// Deterministic.
std::vector<UncoveredPatch> uncovered_patches(const CoverageResult& coverage);
/// "12.5 cm2 at azimuth 45..52 deg, height 1050..1150 mm".
std::string describe(const UncoveredPatch& patch);
/// The first `count` patches described, then "N more patches in plan.json (uncovered)" if any are left.
std::vector<std::string> describe_largest(const std::vector<UncoveredPatch>& patches, std::size_t count);
/// How many patches the console and the report's notes list.
inline constexpr std::size_t kListedPatches = 10;

/// Footprint counts (file comment) of `path` on surface samples: `samples` holds their positions and
/// unit outward normals, `sample_index` is over it. depth (optional): per sample, the depth from the
/// nearest covering footprint's focal plane (NaN when uncovered). The oracle tests apply this same
/// function to the simulator's true surface. Deterministic whatever the thread count.
std::vector<std::uint16_t> footprint_counts(const PointCloud& samples, const NeighbourIndex& sample_index, const Path& path,
                                            const CoverageParams& params, std::vector<float>* depth = nullptr);

/// What the coverage of any path on one model needs that does not depend on the path: the model's
/// area samples (about the scan's spacing apart, 2..5 mm), an index over them, and each part-cloud
/// point's nearest sample (the report colours). Built once per model: the pipeline verifies twice
/// (before and after the touch-up pass), and the samples, their index and the 10^5..10^6 nearest-
/// sample queries were half of each verification.
struct CoverageSamples {
  SurfaceSamples samples;
  PointCloud cloud;                        ///< the samples' positions and normals
  std::shared_ptr<const NeighbourIndex> index;  ///< over `cloud`
  std::vector<std::uint32_t> nearest;      ///< per part-cloud point: its nearest sample
};
CoverageSamples coverage_samples(const PointCloud& part_cloud, const SurfaceModel& model);

/// Coverage and target quality against `model` (file comment; part_cloud: the cloud the model was
/// fitted to, for the per-point report colours). Deterministic whatever the thread count.
CoverageResult simulate_coverage(const PointCloud& part_cloud, const SurfaceModel& model,
                                 const Path& path, const CoverageParams& params);
/// The same on samples made once by coverage_samples(part_cloud, model).
CoverageResult simulate_coverage(const PointCloud& part_cloud, const SurfaceModel& model, const CoverageSamples& samples,
                                 const Path& path, const CoverageParams& params);
/// The same with the model fitted to part_cloud with default parameters.
CoverageResult simulate_coverage(const PointCloud& part_cloud, const NeighbourIndex& index, const Path& path,
                                 const CoverageParams& params);

}  // namespace cleanpath
