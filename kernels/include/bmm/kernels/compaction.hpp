#pragma once
// Stream compaction of a particle block: the particles with a nonzero copy count, in order, with
// their counts as multiplicities (the resampled set as distinct ancestors, particle_resampler.hpp).
#include "bmm/kernels/soa.hpp"

#include <cstddef>
#include <cstdint>

namespace bmm {

/// Writes the particles i0 .. i1 - 1 of `in` with counts[i] > 0, in order, to out[k0 .. end), and
/// double(counts[i]) to multiplicity[k0 .. end). `end - k0` must be the number of such particles.
/// Writes that would land at or past `end` go to slot `scratch` instead (a slot of this block's own,
/// so that blocks compacted in parallel never write each other's outputs); `scratch` must be a valid
/// index of `out` and `multiplicity` outside every block's [k0, end).
///
/// Contract: exact (copies and uint32 -> double conversions only), any i1 - i0 (the SIMD path takes
/// 8 particles at a time where a whole 8-lane store stays below `end`, the tail is scalar).
/// Unchecked: a hot-path kernel.
void compact_copied_particles(const std::uint32_t* counts, QuaternionSpan<double> in, std::size_t i0, std::size_t i1,
                              std::size_t k0, std::size_t end, std::size_t scratch, MutableQuaternionSpan<double> out,
                              double* multiplicity);

}  // namespace bmm
