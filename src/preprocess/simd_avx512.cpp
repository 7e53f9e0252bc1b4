// AVX-512 kernels of the neighbour engine; see simd.hpp. Compiled for baseline x86-64 like the
// rest: only these functions carry target("avx512f"), and nothing calls them unless the CPU has it.
#include "simd.hpp"

#include <atomic>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define CLEANPATH_HAVE_AVX512_KERNELS 1
#include <immintrin.h>
// GCC 12's AVX-512 min/max intrinsics pass _mm512_undefined_pd() as the masked-off source and
// -Wuninitialized flags it where they are inlined (GCC bug 105593); nothing here is uninitialised.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#endif

namespace cleanpath::detail {
namespace {

bool cpu_has_avx512() {
#if defined(CLEANPATH_HAVE_AVX512_KERNELS)
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f");
#else
  return false;
#endif
}

std::atomic<bool>& enabled_flag() {
  static std::atomic<bool> on{cpu_has_avx512()};
  return on;
}

}  // namespace

bool avx512_active() { return enabled_flag().load(std::memory_order_relaxed); }

bool set_avx512_enabled(bool enabled) {
  return enabled_flag().exchange(enabled && cpu_has_avx512(), std::memory_order_relaxed);
}

#if defined(CLEANPATH_HAVE_AVX512_KERNELS)
#define CLEANPATH_AVX512 __attribute__((target("avx512f")))

CLEANPATH_AVX512 std::size_t distances_within_avx512(const double* x, const double* y, const double* z,
                                                      std::size_t m, double qx, double qy, double qz,
                                                      double g, double* d2, double* out) {
  const __m512d QX = _mm512_set1_pd(qx), QY = _mm512_set1_pd(qy), QZ = _mm512_set1_pd(qz),
                G = _mm512_set1_pd(g);
  std::size_t cnt = 0;
  for (std::size_t j = 0; j < m; j += 8) {
    const auto live = static_cast<__mmask8>(m - j >= 8 ? 0xff : (1u << (m - j)) - 1);
    const __m512d dx = _mm512_sub_pd(_mm512_maskz_loadu_pd(live, x + j), QX),
                  dy = _mm512_sub_pd(_mm512_maskz_loadu_pd(live, y + j), QY),
                  dz = _mm512_sub_pd(_mm512_maskz_loadu_pd(live, z + j), QZ);
    // (dx*dx + dy*dy) + dz*dz: the engine's formula, operation for operation.
    const __m512d d = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                                    _mm512_mul_pd(dz, dz));
    _mm512_mask_storeu_pd(d2 + j, live, d);
    const __mmask8 in = _mm512_mask_cmp_pd_mask(live, d, G, _CMP_LE_OQ);
    // Compress into a register, then one full store (a compressing store to memory is
    // microcoded and slow on some CPUs); `out` has 8 slots of slack.
    _mm512_storeu_pd(out + cnt, _mm512_maskz_compress_pd(in, d));
    cnt += static_cast<std::size_t>(__builtin_popcount(in));
  }
  return cnt;
}

namespace {

CLEANPATH_AVX512 inline void cmpx(__m512d& a, __m512d& b) {
  const __m512d lo = _mm512_min_pd(a, b);
  b = _mm512_max_pd(a, b);
  a = lo;
}

CLEANPATH_AVX512 inline __m512d reversed(__m512d v) {
  return _mm512_permutexvar_pd(_mm512_set_epi64(0, 1, 2, 3, 4, 5, 6, 7), v);
}

/// Sorts a bitonic 8-vector ascending: half-cleaners at distances 4, 2, 1.
CLEANPATH_AVX512 inline __m512d merge8(__m512d v) {
  __m512d p = _mm512_shuffle_f64x2(v, v, 0x4E);  // swap the 256-bit halves
  v = _mm512_mask_blend_pd(0xF0, _mm512_min_pd(v, p), _mm512_max_pd(v, p));
  p = _mm512_permutex_pd(v, 0x4E);  // swap element pairs within each half
  v = _mm512_mask_blend_pd(0xCC, _mm512_min_pd(v, p), _mm512_max_pd(v, p));
  p = _mm512_permute_pd(v, 0x55);  // swap neighbours
  return _mm512_mask_blend_pd(0xAA, _mm512_min_pd(v, p), _mm512_max_pd(v, p));
}

}  // namespace

CLEANPATH_AVX512 void sort64_avx512(double* v) {
  __m512d r[8];
  for (int i = 0; i < 8; ++i) r[i] = _mm512_loadu_pd(v + 8 * i);
  // 1. Sort each lane across the 8 registers (Batcher's 19-comparator network for 8 inputs).
  cmpx(r[0], r[1]), cmpx(r[2], r[3]), cmpx(r[4], r[5]), cmpx(r[6], r[7]);
  cmpx(r[0], r[2]), cmpx(r[1], r[3]), cmpx(r[4], r[6]), cmpx(r[5], r[7]);
  cmpx(r[1], r[2]), cmpx(r[5], r[6]);
  cmpx(r[0], r[4]), cmpx(r[1], r[5]), cmpx(r[2], r[6]), cmpx(r[3], r[7]);
  cmpx(r[2], r[4]), cmpx(r[3], r[5]);
  cmpx(r[1], r[2]), cmpx(r[3], r[4]), cmpx(r[5], r[6]);
  // 2. Transpose the 8x8 block: then each register is one sorted run of 8.
  __m512d t[8], u[8];
  for (int i = 0; i < 8; i += 2) {
    t[i] = _mm512_unpacklo_pd(r[i], r[i + 1]);      // lanes 0,2,4,6 of rows i, i+1
    t[i + 1] = _mm512_unpackhi_pd(r[i], r[i + 1]);  // lanes 1,3,5,7
  }
  const __m512i even = _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0);
  const __m512i odd = _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2);
  for (int i = 0; i < 8; i += 4)
    for (int h = 0; h < 2; ++h) {
      u[i + h] = _mm512_permutex2var_pd(t[i + h], even, t[i + 2 + h]);
      u[i + 2 + h] = _mm512_permutex2var_pd(t[i + h], odd, t[i + 2 + h]);
    }
  for (int i = 0; i < 4; ++i) {
    r[i] = _mm512_shuffle_f64x2(u[i], u[i + 4], 0x44);
    r[i + 4] = _mm512_shuffle_f64x2(u[i], u[i + 4], 0xEE);
  }
  // 3. Bitonic merges: 8 runs of 8 -> 4 of 16 -> 2 of 32 -> 1 of 64.
  for (int i = 0; i < 8; i += 2) {
    __m512d b = reversed(r[i + 1]);
    cmpx(r[i], b);
    r[i] = merge8(r[i]), r[i + 1] = merge8(b);
  }
  for (int i = 0; i < 8; i += 4) {
    __m512d b0 = reversed(r[i + 3]), b1 = reversed(r[i + 2]);
    cmpx(r[i], b0), cmpx(r[i + 1], b1);
    cmpx(r[i], r[i + 1]), cmpx(b0, b1);
    r[i] = merge8(r[i]), r[i + 1] = merge8(r[i + 1]), r[i + 2] = merge8(b0), r[i + 3] = merge8(b1);
  }
  {
    __m512d b[4] = {reversed(r[7]), reversed(r[6]), reversed(r[5]), reversed(r[4])};
    for (int i = 0; i < 4; ++i) cmpx(r[i], b[i]);
    cmpx(r[0], r[2]), cmpx(r[1], r[3]), cmpx(r[0], r[1]), cmpx(r[2], r[3]);
    cmpx(b[0], b[2]), cmpx(b[1], b[3]), cmpx(b[0], b[1]), cmpx(b[2], b[3]);
    for (int i = 0; i < 4; ++i) r[i] = merge8(r[i]), r[i + 4] = merge8(b[i]);
  }
  for (int i = 0; i < 8; ++i) _mm512_storeu_pd(v + 8 * i, r[i]);
}

#else

std::size_t distances_within_avx512(const double*, const double*, const double*, std::size_t, double,
                                    double, double, double, double*, double*) {
  return 0;  // never called: avx512_active() is false
}
void sort64_avx512(double*) {}

#endif

}  // namespace cleanpath::detail
