#include "bmm/kernels/compaction.hpp"

#if defined(__AVX512F__) && defined(__AVX512VL__)
#include <immintrin.h>
#endif

#include <array>

namespace bmm::BMM_SIMD_NS {
namespace {

#if defined(__AVX512F__) && defined(__AVX512VL__)
/// For each 8-bit mask, the indices of its set lanes in order, one byte per output lane (the rest
/// 0): the permutation that moves the kept lanes of 8 to the front.
constexpr std::array<std::uint64_t, 256> kept_lanes_table() {
  std::array<std::uint64_t, 256> table{};
  for (unsigned mask = 0; mask < 256; ++mask) {
    unsigned out = 0;
    for (unsigned lane = 0; lane < 8; ++lane)
      if (mask & (1u << lane)) table[mask] |= std::uint64_t{lane} << (8 * out++);
  }
  return table;
}
constexpr std::array<std::uint64_t, 256> kKeptLanes = kept_lanes_table();
#endif

}  // namespace

void compact_copied_particles(const std::uint32_t* counts, QuaternionSpan<double> in, std::size_t i0, std::size_t i1,
                              std::size_t k0, std::size_t end, std::size_t scratch, MutableQuaternionSpan<double> out,
                              double* multiplicity) {
  std::size_t k = k0, i = i0;
#if defined(__AVX512F__) && defined(__AVX512VL__)
  // 8 particles at a time while a full 8-lane store stays within the block's output: each array
  // permuted by the kept lanes' indices (a table look-up) and stored whole; the lanes past the kept
  // ones are overwritten by the next store or the loop below. (A permutation rather than
  // _mm512_maskz_compress_epi64 for the indices: GCC 12 at -O1 -fsanitize=thread drops that
  // instruction's zero-masking.)
  for (; i + 8 <= i1 && k + 8 <= end; i += 8) {
    const __m256i n = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(counts + i));
    const __mmask8 keep = _mm256_cmpneq_epu32_mask(n, _mm256_setzero_si256());
    const __m512i index = _mm512_cvtepu8_epi64(_mm_cvtsi64_si128(static_cast<long long>(kKeptLanes[keep])));
    _mm512_storeu_pd(out.w.data() + k, _mm512_permutexvar_pd(index, _mm512_loadu_pd(in.w.data() + i)));
    _mm512_storeu_pd(out.x.data() + k, _mm512_permutexvar_pd(index, _mm512_loadu_pd(in.x.data() + i)));
    _mm512_storeu_pd(out.y.data() + k, _mm512_permutexvar_pd(index, _mm512_loadu_pd(in.y.data() + i)));
    _mm512_storeu_pd(out.z.data() + k, _mm512_permutexvar_pd(index, _mm512_loadu_pd(in.z.data() + i)));
    _mm512_storeu_pd(multiplicity + k, _mm512_permutexvar_pd(index, _mm512_cvtepu32_pd(n)));
    k += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(keep)));
  }
#endif
  // Branch-free: every particle is written to slot k, which advances past ancestors only; once
  // the block's ancestors are all written, k would be the next block's first slot, so the writes
  // go to the scratch slot instead.
  for (; i < i1; ++i) {
    const std::size_t d = k < end ? k : scratch;
    out.w[d] = in.w[i], out.x[d] = in.x[i], out.y[d] = in.y[i], out.z[d] = in.z[i];
    multiplicity[d] = static_cast<double>(counts[i]);
    k += counts[i] > 0;
  }
}

}  // namespace bmm::BMM_SIMD_NS
