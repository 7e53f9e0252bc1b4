#pragma once
// The one neighbour engine of cleanpath: exact k-nearest-neighbour and radius queries over a
// fixed cloud, built once and reused by every stage that needs neighbours (outlier removal,
// normals, coverage).
//
// Design: the points are bucketed into a uniform grid of cubic cells (64-bit cell keys, points
// stored contiguously in cell order, so one row of cells along x is one contiguous slice). Batch
// kNN walks the occupied cells; all queries of a cell share one candidate block of
// (2w+1)^3 cells, and a query's answer is accepted only when its k-th distance is strictly
// inside the block (so no point outside can be closer or tied). Queries that fail grow w; queries
// still failing (isolated outliers, very non-uniform clouds) go to a nanoflann k-d tree over the
// grid's slots, built lazily on first need (in its own task, overlapping the grid pass; those
// queries run after it). Cells under a quarter of k in their 5^3 block go to the tree at once.
// Results are exact either way and do not depend on the path taken.
//
// Selection (the hot loop): a query's squared distances to all block candidates are computed at
// once; a threshold t2 is tried first (1.2 x the previous answer's k-th d2) and accepted only if
// >= k other candidates fall within it (for the distance-only batch counted and compacted in the
// same pass that computes the distances), else the largest d2 over the previous answer's set in
// the same block (>= k points by construction), else the block bound. Only the candidates within
// t2 are then sorted: for the distance-only batch by a branch-free 64-wide sorting network (after
// nth_element when more than 64 survive and k < 64; else nth_element + sort). All thresholds
// compare the very d2 values the answer is made of, so the k nearest (ties included) are never
// filtered out. The distance pass and the network have SSE2 versions (x86-64's baseline) and
// AVX-512 ones chosen at run time where the CPU has AVX-512F; both give the same bits.
//
// Exactness and ties: distances are computed in double from the float positions as
// dx*dx + dy*dy + dz*dz (dx = double(a.x) - double(b.x), in that order), the same formula the
// tests' brute force uses; neighbours are ordered by (squared distance, index), so ties are broken
// by the smaller point index. "Excluding self" excludes the query's own index only: a duplicate
// point is a neighbour at distance 0.
//
// Threads: batch queries run in parallel with oneTBB over fixed chunks; every result is a pure
// function of the cloud and the query, so output is identical for any thread count.
// Limits: at most 2^32 - 1 points (indices are uint32); positions must be finite.

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "cleanpath/cloud/point_cloud.hpp"

namespace cleanpath {

class Progress;

/// One neighbour: its point index and squared distance (mm²) to the query.
struct Neighbour {
  std::uint32_t index = 0;
  double dist2 = 0;
  friend bool operator==(const Neighbour&, const Neighbour&) = default;
};

/// The k nearest neighbours of every point, excluding itself, in one flat array:
/// neighbours of point i are index[i*k .. i*k+k) (sorted nearest first), with Euclidean distances
/// (mm, float) in distance[] at the same positions.
struct KnnTable {
  std::size_t k = 0;
  std::vector<std::uint32_t> index;
  std::vector<float> distance;
  std::span<const std::uint32_t> neighbours_of(std::size_t i) const { return {index.data() + i * k, k}; }
};

struct NeighbourIndexParams {
  /// Grid cell edge (mm); <= 0: chosen from the cloud (about 8 points per occupied cell).
  double cell_mm = 0.0;
  /// The k of the batch kNN queries to come, 0 if unknown. With automatic cells, grows them for
  /// it to 1.1 x the median distance to the k-th neighbour (sampled on the ~8-points-per-cell
  /// grid, whose isolated points cannot answer and so do not bias it) when that is larger: then
  /// most queries are answered by the 3^3 cells around their own (SOR k = 50: ~15 % faster).
  /// Never changes an answer.
  std::size_t k_hint = 0;
};

class NeighbourIndex {
 public:
  /// Builds the index over `cloud`'s positions (copied; the cloud may change afterwards).
  /// Throws Error for more than 2^32 - 1 points or non-finite positions.
  explicit NeighbourIndex(const PointCloud& cloud, const NeighbourIndexParams& params = {});
  ~NeighbourIndex();
  NeighbourIndex(NeighbourIndex&&) noexcept;
  NeighbourIndex& operator=(NeighbourIndex&&) noexcept;

  std::size_t size() const;
  double cell_mm() const;

  /// The min(k, size()) points nearest to q, sorted by (dist2, index).
  std::vector<Neighbour> knn(const Eigen::Vector3d& q, std::size_t k) const;
  /// Every point with distance <= r from q, sorted by (dist2, index). r < 0 gives nothing.
  std::vector<Neighbour> radius(const Eigen::Vector3d& q, double r) const;
  /// The same points into `out` (cleared first) in the tree's traversal order: deterministic for
  /// the same index and query, but not sorted. For callers that only test each point (no sort, and
  /// no allocation once `out` has grown: the coverage footprints query ~10^4 times per plan).
  void radius_unordered(const Eigen::Vector3d& q, double r, std::vector<Neighbour>& out) const;
  /// Whether some point lies within distance r of q (<= r; r < 0: false): knn(q, 1)'s answer to
  /// "dist2 <= r^2", from the grid cells that can hold such a point, stopping at the first found
  /// (the surface model's measured() test, a query per coverage sample).
  bool any_within(const Eigen::Vector3d& q, double r) const;

  /// Called once per indexed point i with its neighbours (sorted, self excluded). Called from
  /// several threads at once, each i exactly once, in no particular order.
  using Visitor = std::function<void(std::size_t i, std::span<const Neighbour> neighbours)>;

  /// For every indexed point, its min(k, size()-1) nearest other points. Progress (if given)
  /// advances by one per point.
  void for_each_knn(std::size_t k, const Visitor& visit, Progress* progress = nullptr) const;
  /// Called with the squared distances (mm², ascending) of a point's k nearest other points.
  using DistanceVisitor = std::function<void(std::size_t i, std::span<const double> dist2)>;
  /// for_each_knn without the indices (cheaper: no tie-breaking needed; the distances are the
  /// same exact values). Used by outlier removal.
  void for_each_knn_distances(std::size_t k, const DistanceVisitor& visit, Progress* progress = nullptr) const;
  /// For every indexed point, the other points within distance r (sorted).
  void for_each_radius(double r, const Visitor& visit, Progress* progress = nullptr) const;
  /// for_each_knn into a flat table (k = min(k, size()-1)).
  KnnTable knn_all(std::size_t k, Progress* progress = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Median distance from a point to its nearest other point (mm), over up to `max_queries` points
/// chosen deterministically (evenly strided); 0 for fewer than 2 points.
double median_nn_spacing(const PointCloud& cloud, std::size_t max_queries = 100000);
/// The same with `index` already built over `cloud` (the same value: the distances are exact). The
/// surface model and every surface probe used to build an index of their own just for this (13
/// index builds of the part per demo plan).
double median_nn_spacing(const PointCloud& cloud, const NeighbourIndex& index, std::size_t max_queries = 100000);

}  // namespace cleanpath
