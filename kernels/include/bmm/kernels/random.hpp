#pragma once
// Reproducible random variates: the public face of the library's PCG64 streams.
//
// Stream `stream` of `seed` is pcg64(seed, stream) (PCG XSL-RR 128/64). The transforms are the
// library's own (not <random>'s distributions, whose output differs between standard libraries);
// the normals still go through std::log and std::sqrt, so bit-identity holds for one libm:
//   uniform  U = k 2^-53, k the top 53 bits of one 64-bit output, k = 0 redrawn: U in (0, 1);
//   normal   Marsaglia's polar method on pairs of uniforms (two normals per accepted pair).
// Parallel code gives each independent unit of work (a block of samples, a particle range) its
// own stream number, so results do not depend on the thread count.
#include <cstdint>
#include <span>

namespace bmm {

/// splitmix64 (Steele, Lea and Flood 2014): a bijective 64-bit mix of z + 0x9E3779B97F4A7C15, the
/// library's way of deriving independent seeds from (seed, index) pairs, e.g.
/// splitmix64(splitmix64(seed ^ tag) + index).
constexpr std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// Fills `out` with uniforms in (0, 1) (53 random bits each) from stream `stream` of `seed`.
void fill_uniform(std::uint64_t seed, std::uint64_t stream, std::span<double> out);

/// Fills `out` with standard normals from stream `stream` of `seed`.
void fill_standard_normal(std::uint64_t seed, std::uint64_t stream, std::span<double> out);

}  // namespace bmm
