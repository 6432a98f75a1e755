// The running-sum search of a weighted draw (contract in bmm/kernels/prefix_search.hpp).
#include "bmm/kernels/prefix_search.hpp"

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <bit>

namespace bmm {

std::size_t first_prefix_above(const double* prefix, std::size_t begin, std::size_t end, double base, double t) {
  std::size_t i = begin;
#if defined(__AVX512F__)
  // base + prefix is nondecreasing, so of 8 compares the true ones come first: their count is how
  // far to move. The step is 8 unless this is the last group: the next load does not wait for this
  // compare.
  const __m512d vbase = _mm512_set1_pd(base), vt = _mm512_set1_pd(t);
  while (i + 8 < end) {
    const __mmask8 le = _mm512_cmp_pd_mask(_mm512_add_pd(vbase, _mm512_loadu_pd(prefix + i)), vt, _CMP_LE_OQ);
    if (le != 0xFF) {
      i += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(le)));
      break;
    }
    i += 8;
  }
#endif
  while (base + prefix[i] <= t && i + 1 < end) ++i;
  return i;
}

}  // namespace bmm
