// The compaction of copied particles forwarded to the SIMD target chosen at run time
// (compaction_simd.cpp).
#include "bmm/kernels/compaction.hpp"

#include "simd_dispatch.hpp"

BMM_SIMD_DECLARE(void compact_copied_particles(const std::uint32_t*, QuaternionSpan<double>, std::size_t, std::size_t,
                                               std::size_t, std::size_t, std::size_t, MutableQuaternionSpan<double>,
                                               double*);)

namespace bmm {

void compact_copied_particles(const std::uint32_t* counts, QuaternionSpan<double> in, std::size_t i0, std::size_t i1,
                              std::size_t k0, std::size_t end, std::size_t scratch, MutableQuaternionSpan<double> out,
                              double* multiplicity) {
  BMM_SIMD_DISPATCH(compact_copied_particles(counts, in, i0, i1, k0, end, scratch, out, multiplicity))
}

}  // namespace bmm
