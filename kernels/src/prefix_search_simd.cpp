// The running-sum search of a weighted draw (contract in bmm/kernels/prefix_search.hpp), compiled
// per SIMD target (kernels/internal/simd_dispatch.hpp).
#include "bmm/kernels/prefix_search.hpp"

#if defined(__AVX2__) || defined(__SSE2__)
#include <immintrin.h>
#endif

#include <bit>

namespace bmm::BMM_SIMD_NS {

std::size_t first_prefix_above(const double* prefix, std::size_t begin, std::size_t end, double base, double t) {
  std::size_t i = begin;
  // base + prefix is nondecreasing, so of a register's compares the true ones come first: their
  // count is how far to move. The step is a whole register unless this is the last group: the next
  // load does not wait for this compare.
#if defined(__AVX512F__)
  const __m512d vbase = _mm512_set1_pd(base), vt = _mm512_set1_pd(t);
  while (i + 8 < end) {
    const __mmask8 le = _mm512_cmp_pd_mask(_mm512_add_pd(vbase, _mm512_loadu_pd(prefix + i)), vt, _CMP_LE_OQ);
    if (le != 0xFF) {
      i += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(le)));
      break;
    }
    i += 8;
  }
#elif defined(__AVX2__)
  const __m256d vbase = _mm256_set1_pd(base), vt = _mm256_set1_pd(t);
  while (i + 4 < end) {
    const int le = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_add_pd(vbase, _mm256_loadu_pd(prefix + i)), vt, _CMP_LE_OQ));
    if (le != 0xF) {
      i += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(le)));
      break;
    }
    i += 4;
  }
#elif defined(__SSE2__)
  const __m128d vbase = _mm_set1_pd(base), vt = _mm_set1_pd(t);
  while (i + 2 < end) {
    const int le = _mm_movemask_pd(_mm_cmple_pd(_mm_add_pd(vbase, _mm_loadu_pd(prefix + i)), vt));
    if (le != 0x3) {
      i += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(le)));
      break;
    }
    i += 2;
  }
#endif
  while (base + prefix[i] <= t && i + 1 < end) ++i;
  return i;
}

}  // namespace bmm::BMM_SIMD_NS
