// The neighbour engine: a uniform cell grid for batch queries, a lazily built nanoflann k-d tree for
// single queries and for the batch queries the grid cannot answer cheaply. See neighbours.hpp.

#include "cleanpath/preprocess/neighbours.hpp"

#include <nanoflann.hpp>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/progress.hpp"
#include "huge_vector.hpp"
#include "radix_sort.hpp"
#include "simd.hpp"

namespace cleanpath {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint32_t kNoIndex = std::numeric_limits<std::uint32_t>::max();
/// Mean points per occupied cell the automatic cell size aims at.
constexpr double kTargetPerCell = 8.0;
/// Largest block half-width (in cells) a batch kNN query tries before the k-d tree.
constexpr std::int64_t kMaxRing = 4;
/// With a k hint, the cell edge as a multiple of the median k-th neighbour distance: measured best
/// on voxelised radome scans for k = 50 (1-thread SOR time vs cell edge, in units of that
/// distance: 0.83 -> 1.00, 0.99 -> 0.92, 1.06 -> 0.83, 1.13 -> 0.84, 1.21 -> 0.88). Near 1, most
/// queries are answered by the 3^3-cell block around their cell, the rest by the 5^3 one.
constexpr double kCellPerKth = 1.1;

/// The engine's order: by squared distance, ties by index. A functor, so sorts inline it.
struct NbLess {
  bool operator()(const Neighbour& a, const Neighbour& b) const {
    return a.dist2 < b.dist2 || (a.dist2 == b.dist2 && a.index < b.index);
  }
};
constexpr NbLess nb_less{};

/// The distance formula of the whole engine (and of the tests' brute force).
inline double dist2(double ax, double ay, double az, double bx, double by, double bz) {
  const double dx = ax - bx, dy = ay - by, dz = az - bz;
  return dx * dx + dy * dy + dz * dz;
}

/// A pruning bound a hair above d2, so that rounding in the tree's incremental box distances and
/// exact ties never prune a point that belongs in the answer.
inline double slack(double d2) { return std::nextafter(d2 * (1.0 + 1e-9), kInf); }

/// The k-d tree's view of the points: the grid's slots (cell order, so a leaf's points are close
/// in memory too), 3 floats each.
struct TreeAdaptor {
  const float* pts = nullptr;
  std::size_t n = 0;
  std::size_t kdtree_get_point_count() const { return n; }
  double kdtree_get_pt(std::uint32_t i, std::size_t d) const { return pts[3 * std::size_t{i} + d]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const { return false; }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<double, TreeAdaptor, double, std::uint32_t>, TreeAdaptor, 3,
    std::uint32_t>;

/// nanoflann result set keeping exactly the k best by (dist2, index), excluding one index. The
/// tree stores slots (cell order); `idx` maps them to point indices.
class ExactKnnSet {
 public:
  using DistanceType = double;
  using IndexType = std::uint32_t;
  ExactKnnSet(std::size_t k, std::uint32_t exclude, const std::uint32_t* idx, std::vector<Neighbour>& out)
      : k_(k), exclude_(exclude), idx_(idx), out_(out) {
    out_.clear();
  }
  std::size_t size() const { return out_.size(); }
  bool full() const { return out_.size() == k_; }
  double worstDist() const { return worst_; }  // asked at every node: kept, not recomputed
  bool addPoint(double d2, std::uint32_t slot) {
    const std::uint32_t index = idx_[slot];
    if (index == exclude_) return true;
    const Neighbour nb{index, d2};
    if (full()) {
      if (!nb_less(nb, out_.back())) return true;
      out_.pop_back();
    }
    out_.insert(std::upper_bound(out_.begin(), out_.end(), nb, nb_less), nb);
    if (full()) worst_ = slack(out_.back().dist2);
    return true;
  }

 private:
  std::size_t k_;
  std::uint32_t exclude_;
  const std::uint32_t* idx_;
  std::vector<Neighbour>& out_;
  double worst_ = kInf;
};

/// nanoflann result set collecting every point with dist2 <= r2, excluding one index (slots
/// mapped to point indices as above).
class ExactRadiusSet {
 public:
  using DistanceType = double;
  using IndexType = std::uint32_t;
  ExactRadiusSet(double r2, std::uint32_t exclude, const std::uint32_t* idx, std::vector<Neighbour>& out)
      : r2_(r2), worst_(slack(r2)), exclude_(exclude), idx_(idx), out_(out) {
    out_.clear();
  }
  std::size_t size() const { return out_.size(); }
  bool full() const { return true; }
  double worstDist() const { return worst_; }
  bool addPoint(double d2, std::uint32_t slot) {
    if (d2 <= r2_ && idx_[slot] != exclude_) out_.push_back({idx_[slot], d2});
    return true;
  }

 private:
  double r2_, worst_;
  std::uint32_t exclude_;
  const std::uint32_t* idx_;
  std::vector<Neighbour>& out_;
};

/// Width of the network sort of the distance-only kNN (the survivors of the threshold filter).
constexpr std::size_t kSortWidth = 64;
/// The first selection threshold tried: this times the previous accepted query's k-th d2.
constexpr double kGuessFactor = 1.2;

/// Sorts v[0, P) ascending with a bitonic network: no data-dependent branches (the compilers
/// turn a scalar compare-exchange into a branch, hence the SSE2 min/max, x86-64's baseline).
template <std::size_t P>
inline void bitonic_sort(double* v) {
  static_assert(P >= 4 && (P & (P - 1)) == 0);
  for (std::size_t k = 2; k <= P; k <<= 1)
    for (std::size_t j = k >> 1; j > 0; j >>= 1) {
#if defined(__SSE2__)
      if (j == 1) {
        // Neighbours (2i, 2i+1) share a register: exchange within it.
        for (std::size_t i = 0; i < P; i += 2) {
          const __m128d x = _mm_loadu_pd(v + i);
          const __m128d y = _mm_shuffle_pd(x, x, 1);
          const __m128d lo = _mm_min_pd(x, y), hi = _mm_max_pd(x, y);
          _mm_storeu_pd(v + i, (i & k) == 0 ? _mm_unpacklo_pd(lo, hi) : _mm_unpacklo_pd(hi, lo));
        }
        continue;
      }
      for (std::size_t base = 0; base < P; base += 2 * j) {
        const bool up = (base & k) == 0;  // constant over the aligned block of 2j <= k
        for (std::size_t t = 0; t < j; t += 2) {
          const __m128d x = _mm_loadu_pd(v + base + t), y = _mm_loadu_pd(v + base + j + t);
          const __m128d lo = _mm_min_pd(x, y), hi = _mm_max_pd(x, y);
          _mm_storeu_pd(v + base + t, up ? lo : hi);
          _mm_storeu_pd(v + base + j + t, up ? hi : lo);
        }
      }
#else
      for (std::size_t i = 0; i < P; ++i) {
        const std::size_t l = i ^ j;
        if (l <= i) continue;
        const double x = v[i], y = v[l];
        const bool up = (i & k) == 0;
        v[i] = (up == (y < x)) ? y : x;
        v[l] = (up == (y < x)) ? x : y;
      }
#endif
    }
}

/// Per-task scratch buffers of the batch queries.
struct Scratch {
  bool avx512 = detail::avx512_active();  // the AVX-512 kernels (simd.hpp), chosen once per task
  std::vector<double> x, y, z, d2, d2prev, dbuf;
  std::vector<std::uint32_t> id;
  std::vector<Neighbour> buf;
  std::vector<std::uint32_t> pending, failed;
  std::vector<Neighbour> tree_out;
};

}  // namespace

struct NeighbourIndex::Impl {
  std::size_t n = 0;
  detail::HugeVector<float> xyz;  // original order, while the grid is built (released after)

  // The grid: cell (ix, iy, iz) = floor((p - origin) / cell), key = ix + nx * (iy + ny * iz).
  double cell = 1.0;
  double ox = 0, oy = 0, oz = 0;
  std::int64_t nx = 1, ny = 1, nz = 1;
  double eps = 0;                      // absolute slack of the "strictly inside the block" test
  std::vector<std::uint64_t> keys;     // occupied cells, ascending
  std::vector<std::uint32_t> start;    // keys.size() + 1 offsets into pos / idx
  // row_begin[y + ny * z] = the first index into keys of row (y, z) (ny * nz + 1 entries), so a
  // block's rows are found without a search; empty when the grid has too many rows for a table.
  std::vector<std::uint32_t> row_begin;
  detail::HugeVector<float> pos;        // positions in cell order (3 per point)
  detail::HugeVector<std::uint32_t> idx;  // original index of each slot
  // Scratch of build_grid(), released when the constructor is done.
  detail::HugeVector<std::uint64_t> build_keys, build_keys2;
  detail::HugeVector<std::uint32_t> build_order, build_order2;

  mutable std::once_flag tree_once;
  mutable std::unique_ptr<TreeAdaptor> adaptor;
  mutable std::unique_ptr<Tree> tree;

  const Tree& get_tree() const {
    std::call_once(tree_once, [this] {
      adaptor = std::make_unique<TreeAdaptor>(TreeAdaptor{pos.data(), n});
      tree = std::make_unique<Tree>(3, *adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(32));
    });
    return *tree;
  }

  std::int64_t cell_of(double v, double o, std::int64_t count) const {
    const double f = std::floor((v - o) / cell);
    if (!(f >= 0)) return 0;
    return f >= static_cast<double>(count - 1) ? count - 1 : static_cast<std::int64_t>(f);
  }

  /// Buckets the points with cell edge c. False when the grid would need more than 2^62 cells.
  bool build_grid(double c, double minx, double miny, double minz, double maxx, double maxy,
                  double maxz) {
    cell = c;
    ox = minx, oy = miny, oz = minz;
    const double fx = std::floor((maxx - minx) / c) + 1, fy = std::floor((maxy - miny) / c) + 1,
                 fz = std::floor((maxz - minz) / c) + 1;
    if (!(fx * fy * fz < 4.0e18)) return false;
    nx = static_cast<std::int64_t>(fx), ny = static_cast<std::int64_t>(fy),
    nz = static_cast<std::int64_t>(fz);
    eps = 1e-9 * c + 1e-13 * (std::abs(minx) + std::abs(miny) + std::abs(minz) + (maxx - minx) +
                              (maxy - miny) + (maxz - minz));
    // The build scratch is reused by the refinement rebuilds (fresh pages are expensive).
    auto& k = build_keys;
    auto& order = build_order;
    k.resize(n);
    order.resize(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192), [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        const std::int64_t ix = cell_of(xyz[3 * i], ox, nx), iy = cell_of(xyz[3 * i + 1], oy, ny),
                           iz = cell_of(xyz[3 * i + 2], oz, nz);
        k[i] = static_cast<std::uint64_t>(ix + nx * (iy + ny * iz));
        order[i] = static_cast<std::uint32_t>(i);
      }
    });
    detail::radix_sort_pairs(k, order, static_cast<std::uint64_t>(nx * ny * nz - 1), build_keys2,
                             build_order2);
    keys.clear();
    start.clear();
    for (std::size_t i = 0; i < n; ++i)
      if (i == 0 || k[i] != k[i - 1]) {
        keys.push_back(k[i]);
        start.push_back(static_cast<std::uint32_t>(i));
      }
    start.push_back(static_cast<std::uint32_t>(n));
    build_rows();
    pos.resize(3 * n);
    idx.resize(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192), [&](const auto& r) {
      for (std::size_t s = r.begin(); s < r.end(); ++s)
        for (int d = 0; d < 3; ++d) pos[3 * s + d] = xyz[3 * std::size_t{order[s]} + d];
    });
    std::copy(order.begin(), order.end(), idx.begin());
    return true;
  }

  void build_rows() {
    row_begin.clear();
    const double rows = static_cast<double>(ny) * static_cast<double>(nz);
    if (rows > std::max(double{1 << 20}, 4.0 * static_cast<double>(keys.size()))) return;
    const auto R = static_cast<std::uint64_t>(ny * nz);
    row_begin.resize(R + 1);
    std::size_t i = 0;
    const auto unx = static_cast<std::uint64_t>(nx);
    for (std::uint64_t r = 0; r <= R; ++r) {
      while (i < keys.size() && keys[i] / unx < r) ++i;
      row_begin[r] = static_cast<std::uint32_t>(i);
    }
  }

  /// The median, over up to 257 evenly strided points, of the distance to their k-th nearest
  /// other point, found exactly on the grid (points whose 9^3-cell block cannot answer are
  /// skipped: isolated points do not size the cells). 0 when no sample is answered.
  double median_kth_distance(std::size_t k) const {
    const std::size_t samples = std::min<std::size_t>(n, 257);
    std::vector<double> kth;
    Scratch s;
    for (std::size_t j = 0; j < samples; ++j) {
      const std::size_t t = j * n / samples;  // a slot: cell order, so spread over the cells
      const double qx = pos[3 * t], qy = pos[3 * t + 1], qz = pos[3 * t + 2];
      const std::int64_t cx = cell_of(qx, ox, nx), cy = cell_of(qy, oy, ny), cz = cell_of(qz, oz, nz);
      for (std::int64_t w = 1; w <= kMaxRing; ++w) {
        gather(cx, cy, cz, w, s);
        if (s.x.size() < k + 1) continue;
        distances(qx, qy, qz, s);
        std::vector<double> d(s.d2.begin(), s.d2.begin() + static_cast<std::ptrdiff_t>(s.x.size()));
        std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());  // d[0] is q
        const double r = std::sqrt(d[k]);
        const double bound = inside_bound(qx, qy, qz, cx, cy, cz, w);
        if (r < bound - eps) {
          kth.push_back(r);
          break;
        }
      }
    }
    if (kth.empty()) return 0;
    const auto mid = kth.begin() + static_cast<std::ptrdiff_t>(kth.size() / 2);
    std::nth_element(kth.begin(), mid, kth.end());
    return *mid;
  }

  void cell_coords(std::uint64_t key, std::int64_t& cx, std::int64_t& cy, std::int64_t& cz) const {
    const auto k = static_cast<std::int64_t>(key);
    cx = k % nx;
    cy = (k / nx) % ny;
    cz = k / (nx * ny);
  }

  bool block_covers_all(std::int64_t cx, std::int64_t cy, std::int64_t cz, std::int64_t w) const {
    return cx - w <= 0 && cx + w >= nx - 1 && cy - w <= 0 && cy + w >= ny - 1 && cz - w <= 0 &&
           cz + w >= nz - 1;
  }

  /// Visits the slot ranges [b, e) of the block of cells within Chebyshev distance w of (cx,cy,cz)
  /// along y and z and the x range [x0, x1]; each row of x cells is one contiguous slice.
  template <class F>
  void for_block(std::int64_t cx, std::int64_t cy, std::int64_t cz, std::int64_t wx, std::int64_t wy,
                 std::int64_t wz, F&& f) const {
    const std::int64_t x0 = std::max<std::int64_t>(0, cx - wx), x1 = std::min(nx - 1, cx + wx);
    const std::int64_t y0 = std::max<std::int64_t>(0, cy - wy), y1 = std::min(ny - 1, cy + wy);
    const std::int64_t z0 = std::max<std::int64_t>(0, cz - wz), z1 = std::min(nz - 1, cz + wz);
    if (!row_begin.empty()) {
      const std::uint64_t* kd = keys.data();
      for (std::int64_t z = z0; z <= z1; ++z)
        for (std::int64_t y = y0; y <= y1; ++y) {
          const auto r = static_cast<std::size_t>(y + ny * z);
          std::size_t a = row_begin[r];
          const std::size_t e = row_begin[r + 1];
          if (a == e) continue;
          const auto base = static_cast<std::uint64_t>(nx) * r;
          const std::uint64_t k0 = base + static_cast<std::uint64_t>(x0), k1 = base + static_cast<std::uint64_t>(x1);
          if (e - a > 16) a = static_cast<std::size_t>(std::lower_bound(kd + a, kd + e, k0) - kd);
          else while (a < e && kd[a] < k0) ++a;
          std::size_t b = a;
          while (b < e && kd[b] <= k1) ++b;
          if (b > a) f(start[a], start[b]);
        }
      return;
    }
    auto it = keys.begin();
    for (std::int64_t z = z0; z <= z1; ++z)
      for (std::int64_t y = y0; y <= y1; ++y) {
        const auto k0 = static_cast<std::uint64_t>(x0 + nx * (y + ny * z));
        const auto k1 = static_cast<std::uint64_t>(x1 + nx * (y + ny * z));
        it = std::lower_bound(it, keys.end(), k0);
        auto jt = it;
        while (jt != keys.end() && *jt <= k1) ++jt;
        const auto a = static_cast<std::size_t>(it - keys.begin()),
                   b = static_cast<std::size_t>(jt - keys.begin());
        if (b > a) f(start[a], start[b]);
        it = jt;
      }
  }

  std::size_t block_count(std::int64_t cx, std::int64_t cy, std::int64_t cz, std::int64_t w) const {
    std::size_t m = 0;
    for_block(cx, cy, cz, w, w, w, [&](std::uint32_t b, std::uint32_t e) { m += e - b; });
    return m;
  }

  void gather(std::int64_t cx, std::int64_t cy, std::int64_t cz, std::int64_t w, Scratch& s) const {
    s.x.clear(), s.y.clear(), s.z.clear(), s.id.clear();
    for_block(cx, cy, cz, w, w, w, [&](std::uint32_t b, std::uint32_t e) {
      for (std::uint32_t t = b; t < e; ++t) {
        s.x.push_back(pos[3 * std::size_t{t}]);
        s.y.push_back(pos[3 * std::size_t{t} + 1]);
        s.z.push_back(pos[3 * std::size_t{t} + 2]);
        s.id.push_back(idx[t]);
      }
    });
  }

  /// Distance from q to the nearest face of the block that has cells beyond it (kInf if none).
  double inside_bound(double qx, double qy, double qz, std::int64_t cx, std::int64_t cy,
                      std::int64_t cz, std::int64_t w) const {
    double b = kInf;
    auto axis = [&](double q, double o, std::int64_t c, std::int64_t count) {
      if (c - w > 0) b = std::min(b, q - (o + static_cast<double>(c - w) * cell));
      if (c + w < count - 1) b = std::min(b, o + static_cast<double>(c + w + 1) * cell - q);
    };
    axis(qx, ox, cx, nx);
    axis(qy, oy, cy, ny);
    axis(qz, oz, cz, nz);
    return b;
  }

  void tree_knn(const double* q, std::size_t k, std::uint32_t exclude, std::vector<Neighbour>& out) const {
    out.clear();
    if (k == 0 || n == 0) return;
    ExactKnnSet set(k, exclude, idx.data(), out);
    get_tree().findNeighbors(set, q, nanoflann::SearchParams());
  }

  /// Whether some indexed point lies within r of q (distance <= r): the cells that can hold one,
  /// q's own cell first, stopping at the first; the tree's nearest point when the block would be
  /// large. The same answer as knn(q, 1)'s dist2 <= r^2 (the same d2 values), without the search
  /// for the nearest.
  bool any_within(const double* q, double r) const {
    if (n == 0 || !(r >= 0)) return false;
    const double r2 = r * r;
    const double wf = keys.empty() ? kInf : std::ceil(r / cell);
    if (wf <= 8) {
      const auto w = static_cast<std::int64_t>(wf);
      const std::int64_t cx = cell_of(q[0], ox, nx), cy = cell_of(q[1], oy, ny), cz = cell_of(q[2], oz, nz);
      bool found = false;
      const auto test = [&](std::uint32_t b, std::uint32_t e) {
        for (std::uint32_t t = b; t < e && !found; ++t)
          found = dist2(pos[3 * std::size_t{t}], pos[3 * std::size_t{t} + 1], pos[3 * std::size_t{t} + 2], q[0], q[1],
                        q[2]) <= r2;
      };
      for_block(cx, cy, cz, 0, 0, 0, test);
      if (!found) for_block(cx, cy, cz, w, w, w, test);
      return found;
    }
    std::vector<Neighbour> out;
    tree_knn(q, 1, kNoIndex, out);
    return !out.empty() && out.front().dist2 <= r2;
  }

  void tree_radius(const double* q, double r, std::uint32_t exclude, std::vector<Neighbour>& out,
                   bool sorted = true) const {
    out.clear();
    if (!(r >= 0) || n == 0) return;
    ExactRadiusSet set(r * r, exclude, idx.data(), out);
    get_tree().findNeighbors(set, q, nanoflann::SearchParams());
    if (sorted) std::sort(out.begin(), out.end(), nb_less);
  }

  /// s.d2[0, m) = squared distances from q to the m gathered candidates (vectorised).
  static void distances(double qx, double qy, double qz, Scratch& s) {
    const std::size_t m = s.x.size();
    if (s.d2.size() < m) s.d2.resize(m);
    const double* x = s.x.data();
    const double* y = s.y.data();
    const double* z = s.z.data();
    double* d2s = s.d2.data();
    for (std::size_t j = 0; j < m; ++j) d2s[j] = dist2(x[j], y[j], z[j], qx, qy, qz);
  }

  /// A threshold t2 such that at least k candidates other than `self` have d2 <= t2: the largest
  /// d2 (to q) over the previous accepted query's answer set in the same candidate block (its k
  /// neighbours, plus itself, all candidates: prev_d2 <= prev_kth2), self excluded. Those are >= k
  /// points within t2 of q, so q's k nearest all have d2 <= t2 (ties included). Exact: it compares
  /// the very d2 values selection uses.
  static double prev_set_threshold(const Scratch& s, std::uint32_t self, double prev_kth2) {
    const std::size_t m = s.x.size();
    const double* d2s = s.d2.data();
    const double* pd = s.d2prev.data();
    const std::uint32_t* id = s.id.data();
    double t2 = 0;
    for (std::size_t j = 0; j < m; ++j) {
      const double v = ((pd[j] <= prev_kth2) & (id[j] != self)) ? d2s[j] : 0.0;
      t2 = v > t2 ? v : t2;
    }
    return t2;
  }

  /// Selects into s.buf[0, result) the min(k, found) nearest candidates with s.d2 <= t2,
  /// excluding `self`, sorted by (dist2, index); returns the count. distances() must have run.
  static std::size_t select(std::uint32_t self, std::size_t k, double t2, Scratch& s) {
    const std::size_t m = s.x.size();
    if (s.buf.size() < m) s.buf.resize(m);
    Neighbour* buf = s.buf.data();
    const double* d2s = s.d2.data();
    const std::uint32_t* id = s.id.data();
    std::size_t cnt = 0;
    for (std::size_t j = 0; j < m; ++j) {
      buf[cnt] = {id[j], d2s[j]};
      cnt += (d2s[j] <= t2) & (id[j] != self);
    }
    if (cnt > k) {
      std::nth_element(buf, buf + k, buf + cnt, nb_less);
      cnt = k;
    }
    std::sort(buf, buf + cnt, nb_less);
    return cnt;
  }

  /// Number of candidates with s.d2 <= t2 (the query itself included: it is always a candidate
  /// of its own block, at d2 = 0). Branch free; vectorised.
  static std::size_t count_within(const Scratch& s, double t2) {
    const std::size_t m = s.x.size();
    const double* d2s = s.d2.data();
    std::size_t c = 0;
    for (std::size_t j = 0; j < m; ++j) c += d2s[j] <= t2 ? 1 : 0;
    return c;
  }

  /// distances() fused with the first selection: also compacts the d2 values <= g into
  /// s.dbuf[0, result) (in candidate order; the query itself, at 0, included). One pass instead of
  /// distances + counting + compaction when the guess g holds. Same d2 formula, same values.
  static std::size_t distances_within(double qx, double qy, double qz, double g, Scratch& s) {
    const std::size_t m = s.x.size();
    if (s.d2.size() < m) s.d2.resize(m);
    if (s.dbuf.size() < m + kSortWidth) s.dbuf.resize(m + kSortWidth);
    const double* x = s.x.data();
    const double* y = s.y.data();
    const double* z = s.z.data();
    double* d2s = s.d2.data();
    double* out = s.dbuf.data();
    if (s.avx512) return detail::distances_within_avx512(x, y, z, m, qx, qy, qz, g, d2s, out);
    std::size_t cnt = 0, j = 0;
#if defined(__SSE2__)
    const __m128d QX = _mm_set1_pd(qx), QY = _mm_set1_pd(qy), QZ = _mm_set1_pd(qz), G = _mm_set1_pd(g);
    for (; j + 2 <= m; j += 2) {
      const __m128d dx = _mm_sub_pd(_mm_loadu_pd(x + j), QX), dy = _mm_sub_pd(_mm_loadu_pd(y + j), QY),
                    dz = _mm_sub_pd(_mm_loadu_pd(z + j), QZ);
      // (dx*dx + dy*dy) + dz*dz: dist2()'s order of operations, so the very same values.
      const __m128d d = _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)), _mm_mul_pd(dz, dz));
      _mm_storeu_pd(d2s + j, d);
      const int mask = _mm_movemask_pd(_mm_cmple_pd(d, G));
      _mm_storel_pd(out + cnt, d);
      cnt += static_cast<std::size_t>(mask & 1);
      _mm_storeh_pd(out + cnt, d);
      cnt += static_cast<std::size_t>(mask >> 1);
    }
#endif
    for (; j < m; ++j) {
      const double v = dist2(x[j], y[j], z[j], qx, qy, qz);
      d2s[j] = v;
      out[cnt] = v;
      cnt += v <= g ? 1 : 0;
    }
    return cnt;
  }

  /// Sorts the cnt (>= 1) values compacted into s.dbuf[0, cnt) (the query's own 0 among them) and
  /// returns min(cnt - 1, k): then s.dbuf[1, 1 + result) are the smallest d2 of the others.
  static std::size_t finish_dist(std::size_t k, std::size_t cnt, Scratch& s) {
    double* buf = s.dbuf.data();
    if (cnt > kSortWidth && cnt > k + 1) {
      // More survivors than the network sorts: keep the k + 1 smallest (unordered) first.
      std::nth_element(buf, buf + k + 1, buf + cnt);
      cnt = k + 1;
    }
    if (cnt <= kSortWidth) {
      // The usual case: a branch-free network sort of the few survivors.
      for (std::size_t j = cnt; j < kSortWidth; ++j) buf[j] = kInf;
      static_assert(kSortWidth == 64);
      if (s.avx512) detail::sort64_avx512(buf);
      else bitonic_sort<kSortWidth>(buf);
    } else {
      std::sort(buf, buf + cnt);
    }
    return std::min(cnt - 1, k);
  }

  /// As select(), distances only: s.dbuf[1, 1 + result) = the min(k, found) smallest d2 of the
  /// other candidates, ascending. The query itself is kept in the selection (it is a candidate at
  /// d2 = 0, so after sorting s.dbuf[0] == 0) and skipped by starting at 1: dropping one zero
  /// gives the same values whether that zero was the query or a duplicate of it.
  static std::size_t select_dist(std::size_t k, double t2, Scratch& s) {
    const std::size_t m = s.x.size();
    if (s.dbuf.size() < m + kSortWidth) s.dbuf.resize(m + kSortWidth);
    double* buf = s.dbuf.data();
    const double* d2s = s.d2.data();
    std::size_t cnt = 0;
    for (std::size_t j = 0; j < m; ++j) {
      buf[cnt] = d2s[j];
      cnt += d2s[j] <= t2 ? 1 : 0;
    }
    return finish_dist(k, cnt, s);
  }

  /// Batch kNN; DistOnly: the visitor gets the ascending dist2 values only (no indices).
  template <bool DistOnly, class V>
  void batch_knn_impl(std::size_t k, const V& visit, Progress* progress) const {
    if (n == 0) return;
    k = std::min(k, n - 1);
    const std::size_t max_candidates = 64 * (k + 1) + 4096;
    // Queries the grid cannot answer are deferred to a k-d tree pass after the grid pass; the tree
    // is built (once, lazily) in a task of its own as soon as the first such query shows up, so
    // its serial build overlaps the grid work instead of stalling every thread.
    tbb::task_group tree_build;
    std::atomic<bool> tree_started{false};
    tbb::enumerable_thread_specific<std::vector<std::uint32_t>> deferred;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, keys.size(), 16), [&](const auto& range) {
      Scratch s;
      bool have_guess = false;  // the last accepted query's k-th d2 (this task, any block)
      double guess_kth2 = 0;
      for (std::size_t ci = range.begin(); ci < range.end(); ++ci) {
        std::int64_t cx, cy, cz;
        cell_coords(keys[ci], cx, cy, cz);
        s.pending.clear();
        for (std::uint32_t t = start[ci]; t < start[ci + 1]; ++t) s.pending.push_back(t);
        std::int64_t w = 1;
        while (w <= kMaxRing && !block_covers_all(cx, cy, cz, w)) {
          const std::size_t c = block_count(cx, cy, cz, w);
          if (c >= 3 * (k + 1)) break;
          // Isolated: under a quarter of k in the 5^3 block, the grid will not do (the counting
          // of the larger blocks was most of such a point's grid cost).
          if (w == 2 && 4 * c < k + 1) {
            w = kMaxRing + 1;
            break;
          }
          ++w;
        }
        while (!s.pending.empty()) {
          bool use_tree = w > kMaxRing;
          if (!use_tree) {
            gather(cx, cy, cz, w, s);
            use_tree = s.x.size() > max_candidates;
          }
          if (use_tree) {
            if (!tree_started.exchange(true)) tree_build.run([this] { get_tree(); });
            auto& d = deferred.local();
            d.insert(d.end(), s.pending.begin(), s.pending.end());
            break;
          }
          const std::size_t m = s.x.size();
          if (s.d2prev.size() < m) s.d2prev.resize(m);
          s.failed.clear();
          bool have_prev = false;  // an accepted query of this block, its d2 in s.d2prev
          double prev_kth2 = 0;
          for (std::uint32_t t : s.pending) {
            const double qx = pos[3 * std::size_t{t}], qy = pos[3 * std::size_t{t} + 1],
                         qz = pos[3 * std::size_t{t} + 2];
            // An accepted answer lies strictly inside the block: nothing beyond `bound` counts.
            const double bound = inside_bound(qx, qy, qz, cx, cy, cz, w);
            const double tb = bound == kInf ? kInf : slack(bound * bound);
            // The selection threshold t2 must leave at least k other candidates (then q's k
            // nearest all have d2 <= t2). Try a little above the last accepted query's k-th
            // distance (the density varies slowly), checked by counting; else the bound of the
            // previous answer in this block; else the block bound itself.
            double t2 = tb;
            std::size_t within = 0;  // > 0: the values <= t2 are already in s.dbuf (DistOnly)
            if (have_guess && k > 0) {
              const double g = std::min(tb, guess_kth2 * kGuessFactor);
              std::size_t c;
              if constexpr (DistOnly) {
                c = distances_within(qx, qy, qz, g, s);
              } else {
                distances(qx, qy, qz, s);
                c = count_within(s, g);
              }
              if (c >= k + 1) t2 = g, within = c;
              else if (have_prev) t2 = std::min(tb, prev_set_threshold(s, idx[t], prev_kth2));
            } else {
              distances(qx, qy, qz, s);
            }
            std::size_t got;
            if constexpr (DistOnly) got = within > 0 ? finish_dist(k, within, s) : select_dist(k, t2, s);
            else got = select(idx[t], k, t2, s);
            const double kth = k == 0 ? 0.0 : DistOnly ? s.dbuf[k] : s.buf[k - 1].dist2;
            const bool ok = got == k && (bound == kInf || std::sqrt(kth) < bound - eps);
            if (!ok) {
              s.failed.push_back(t);
              continue;
            }
            if constexpr (DistOnly) visit(idx[t], std::span<const double>(s.dbuf.data() + 1, k));
            else visit(idx[t], std::span<const Neighbour>(s.buf.data(), k));
            if (k > 0) {
              have_prev = true;
              prev_kth2 = kth;
              have_guess = true;
              guess_kth2 = kth;
              s.d2.swap(s.d2prev);
            }
          }
          s.pending.swap(s.failed);
          ++w;
        }
        if (progress) progress->add(start[ci + 1] - start[ci]);
      }
    });
    if (!tree_started) return;
    tree_build.wait();
    std::vector<std::uint32_t> rest;
    for (const auto& d : deferred) rest.insert(rest.end(), d.begin(), d.end());
    std::sort(rest.begin(), rest.end());  // a fixed order (each answer is independent anyway)
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rest.size(), 64), [&](const auto& range) {
      std::vector<Neighbour> tree_out;
      std::vector<double> dbuf;
      for (std::size_t j = range.begin(); j < range.end(); ++j) {
        const std::uint32_t t = rest[j];
        const double q[3] = {pos[3 * std::size_t{t}], pos[3 * std::size_t{t} + 1], pos[3 * std::size_t{t} + 2]};
        tree_knn(q, k, idx[t], tree_out);
        if constexpr (DistOnly) {
          dbuf.resize(tree_out.size());
          for (std::size_t i = 0; i < tree_out.size(); ++i) dbuf[i] = tree_out[i].dist2;
          visit(idx[t], std::span<const double>(dbuf));
        } else {
          visit(idx[t], std::span<const Neighbour>(tree_out));
        }
      }
    });
  }

  void batch_knn(std::size_t k, const Visitor& visit, Progress* progress) const {
    batch_knn_impl<false>(k, visit, progress);
  }

  void batch_radius(double r, const Visitor& visit, Progress* progress) const {
    if (n == 0) return;
    const double r2 = r >= 0 ? r * r : -1.0;
    const double wf = r >= 0 ? std::ceil(r / cell) : 0.0;
    const bool grid_ok = wf <= 15;
    const auto w = static_cast<std::int64_t>(grid_ok ? wf : 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, keys.size(), 16), [&](const auto& range) {
      Scratch s;
      for (std::size_t ci = range.begin(); ci < range.end(); ++ci) {
        bool use_tree = !grid_ok;
        if (!use_tree) {
          std::int64_t cx, cy, cz;
          cell_coords(keys[ci], cx, cy, cz);
          gather(cx, cy, cz, w, s);
          use_tree = s.x.size() > 65536;
        }
        for (std::uint32_t t = start[ci]; t < start[ci + 1]; ++t) {
          const double q[3] = {pos[3 * std::size_t{t}], pos[3 * std::size_t{t} + 1],
                               pos[3 * std::size_t{t} + 2]};
          if (use_tree) {
            tree_radius(q, r, idx[t], s.tree_out);
            visit(idx[t], std::span<const Neighbour>(s.tree_out));
            continue;
          }
          distances(q[0], q[1], q[2], s);
          const std::size_t got = select(idx[t], s.x.size(), r2, s);
          visit(idx[t], std::span<const Neighbour>(s.buf.data(), got));
        }
        if (progress) progress->add(start[ci + 1] - start[ci]);
      }
    });
  }
};

NeighbourIndex::NeighbourIndex(const PointCloud& cloud, const NeighbourIndexParams& params)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const std::size_t n = cloud.size();
  if (n >= kNoIndex)
    fail("neighbour index: " + std::to_string(n) + " points is more than the 4294967294 supported");
  if (!(params.cell_mm <= 0 || std::isfinite(params.cell_mm)))
    fail("neighbour index: cell size must be finite");
  m.n = n;
  m.xyz.resize(3 * n);
  double lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) {
      const float v = cloud.positions[i][d];
      if (!std::isfinite(v))
        fail("neighbour index: point " + std::to_string(i) + " has a non-finite coordinate");
      m.xyz[3 * i + d] = v;
      lo[d] = std::min(lo[d], double{v});
      hi[d] = std::max(hi[d], double{v});
    }
  if (n == 0) {
    m.start.push_back(0);
    return;
  }
  const double ext[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  const double emax = std::max({ext[0], ext[1], ext[2]});
  double c = params.cell_mm;
  const bool automatic = !(c > 0);
  if (automatic) {
    if (emax <= 0) {
      c = 1.0;
    } else {
      double vol = 1.0;
      for (double e : ext) vol *= std::max(e, emax * 1e-3);
      c = std::cbrt(vol / static_cast<double>(n) * kTargetPerCell);
    }
  }
  auto build = [&](double cell) {
    while (!m.build_grid(cell, lo[0], lo[1], lo[2], hi[0], hi[1], hi[2])) cell *= 2;
  };
  build(c);
  if (automatic && emax > 0) {
    // Refine towards kTargetPerCell: assume a surface (count ~ c^2) first, then use the measured
    // growth exponent.
    double prev_c = m.cell, prev_m = static_cast<double>(n) / static_cast<double>(m.keys.size());
    double dim = 2.0;
    for (int iter = 0; iter < 2; ++iter) {
      if (prev_m > kTargetPerCell / 1.6 && prev_m < kTargetPerCell * 1.6) break;
      build(prev_c * std::pow(kTargetPerCell / prev_m, 1.0 / dim));
      const double cur_m = static_cast<double>(n) / static_cast<double>(m.keys.size());
      if (cur_m != prev_m && m.cell != prev_c) {
        const double est = std::log(cur_m / prev_m) / std::log(m.cell / prev_c);
        dim = std::clamp(est, 0.5, 3.0);
      }
      prev_c = m.cell, prev_m = cur_m;
    }
  }
  if (automatic && emax > 0 && params.k_hint > 0 && params.k_hint < n) {
    // Size the cells for the batch kNN to come: its cost is lowest when a 5^3-cell block's bound
    // (>= 2 cells from the query) clears the typical k-th distance with some margin.
    const double rk = m.median_kth_distance(params.k_hint);
    if (rk > 0) {
      // Only ever larger cells: for small k the per-cell overhead favours the ~8 points per cell.
      const double want = kCellPerKth * rk;
      if (want > 1.05 * m.cell) build(want);
    }
  }
  m.xyz = {};
  m.build_keys = {}, m.build_keys2 = {};
  m.build_order = {}, m.build_order2 = {};
}

NeighbourIndex::~NeighbourIndex() = default;
NeighbourIndex::NeighbourIndex(NeighbourIndex&&) noexcept = default;
NeighbourIndex& NeighbourIndex::operator=(NeighbourIndex&&) noexcept = default;

std::size_t NeighbourIndex::size() const { return impl_->n; }
double NeighbourIndex::cell_mm() const { return impl_->cell; }

std::vector<Neighbour> NeighbourIndex::knn(const Eigen::Vector3d& q, std::size_t k) const {
  std::vector<Neighbour> out;
  impl_->tree_knn(q.data(), std::min(k, impl_->n), kNoIndex, out);
  return out;
}

std::vector<Neighbour> NeighbourIndex::radius(const Eigen::Vector3d& q, double r) const {
  std::vector<Neighbour> out;
  impl_->tree_radius(q.data(), r, kNoIndex, out);
  return out;
}

bool NeighbourIndex::any_within(const Eigen::Vector3d& q, double r) const { return impl_->any_within(q.data(), r); }

void NeighbourIndex::radius_unordered(const Eigen::Vector3d& q, double r, std::vector<Neighbour>& out) const {
  impl_->tree_radius(q.data(), r, kNoIndex, out, false);
}

void NeighbourIndex::for_each_knn(std::size_t k, const Visitor& visit, Progress* progress) const {
  impl_->batch_knn(k, visit, progress);
}

void NeighbourIndex::for_each_radius(double r, const Visitor& visit, Progress* progress) const {
  impl_->batch_radius(r, visit, progress);
}

void NeighbourIndex::for_each_knn_distances(std::size_t k, const DistanceVisitor& visit,
                                            Progress* progress) const {
  impl_->batch_knn_impl<true>(k, visit, progress);
}

KnnTable NeighbourIndex::knn_all(std::size_t k, Progress* progress) const {
  KnnTable t;
  const std::size_t n = impl_->n;
  t.k = n == 0 ? 0 : std::min(k, n - 1);
  t.index.resize(n * t.k);
  t.distance.resize(n * t.k);
  impl_->batch_knn(t.k, [&t](std::size_t i, std::span<const Neighbour> nb) {
    for (std::size_t j = 0; j < nb.size(); ++j) {
      t.index[i * t.k + j] = nb[j].index;
      t.distance[i * t.k + j] = static_cast<float>(std::sqrt(nb[j].dist2));
    }
  }, progress);
  return t;
}

double median_nn_spacing(const PointCloud& cloud, std::size_t max_queries) {
  if (cloud.size() < 2 || max_queries == 0) return 0.0;
  return median_nn_spacing(cloud, NeighbourIndex(cloud), max_queries);
}

double median_nn_spacing(const PointCloud& cloud, const NeighbourIndex& index, std::size_t max_queries) {
  const std::size_t n = cloud.size();
  const std::size_t m = std::min(max_queries, n);
  if (n < 2 || m == 0) return 0.0;
  if (index.size() != n)
    fail(fmt::format("median_nn_spacing: the index has {} points, the cloud {}", index.size(), n));
  std::vector<double> d(m);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m, 1024), [&](const auto& r) {
    for (std::size_t j = r.begin(); j < r.end(); ++j) {
      const std::size_t i = j * n / m;  // evenly strided, deterministic
      const auto nb = index.knn(cloud.positions[i].cast<double>(), 2);
      // The nearest other point: skip the query itself (a duplicate at distance 0 counts).
      d[j] = std::sqrt(nb[0].index == i ? nb[1].dist2 : nb[0].dist2);
    }
  });
  const auto mid = d.begin() + static_cast<std::ptrdiff_t>(m / 2);
  std::nth_element(d.begin(), mid, d.end());
  if (m % 2 == 1) return *mid;
  const double upper = *mid;
  const double lower = *std::max_element(d.begin(), mid);
  return 0.5 * (lower + upper);
}

}  // namespace cleanpath
