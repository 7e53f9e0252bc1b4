#pragma once
// The neighbour engine's AVX-512 kernels, private to preprocess/: chosen at run time on CPUs that
// have AVX-512F (the build targets baseline x86-64, whose SSE2 versions in neighbours.cpp are the
// fallback). Results are bit-identical to the fallback's: the distances use the same operations
// in the same order (mul, add; the library is built with -ffp-contract=off, so never fused), and a
// sorted array is unique. Tests run both and compare (tests/preprocess/test_simd.cpp).

#include <cstddef>

namespace cleanpath::detail {

/// True when the CPU has AVX-512F and the kernels are not switched off.
bool avx512_active();
/// Switches the AVX-512 kernels off (false) or back on where the CPU has them (true); returns the
/// previous avx512_active(). For tests and benchmarks; not thread safe against running queries.
bool set_avx512_enabled(bool enabled);

/// d2[j] = (x[j]-qx)^2 + (y[j]-qy)^2 + (z[j]-qz)^2 for j < m, as ((dx*dx + dy*dy) + dz*dz), and
/// the d2 values <= g compacted into out[0, result) in j order. `out` must have room for m + 8.
/// Requires avx512_active().
std::size_t distances_within_avx512(const double* x, const double* y, const double* z, std::size_t m,
                                    double qx, double qy, double qz, double g, double* d2, double* out);

/// Sorts v[0, 64) ascending (no NaNs). Requires avx512_active().
void sort64_avx512(double* v);

}  // namespace cleanpath::detail
