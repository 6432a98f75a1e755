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

/// Fills `out` with uniforms in (0, 1) (53 random bits each) from stream `stream` of `seed`.
void fill_uniform(std::uint64_t seed, std::uint64_t stream, std::span<double> out);

/// Fills `out` with standard normals from stream `stream` of `seed`.
void fill_standard_normal(std::uint64_t seed, std::uint64_t stream, std::span<double> out);

}  // namespace bmm
