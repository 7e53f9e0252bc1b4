#pragma once
// Counter-based randomness shared by the samplers (mesh sampling, the scanner simulator): every
// random number is a pure function of (seed, item, draw), so output is identical for any thread
// count and any library's <random> implementation.

#include <cstdint>

namespace cleanpath {

/// SplitMix64's finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mix of z + golden gamma.
constexpr std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

/// The top 53 bits of x as a double in [0, 1).
constexpr double unit_double(std::uint64_t x) { return static_cast<double>(x >> 11) * 0x1.0p-53; }

}  // namespace cleanpath
