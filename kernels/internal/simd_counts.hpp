#pragma once
// Private: the integer SIMD steps of the resampling kernels (engine/src/resampling_simd.cpp), behind
// inline functions so that the engine holds no intrinsics. Each has an AVX-512 body and a scalar
// (or no-op) fallback that the caller completes; results are exact and equal on both paths.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace bmm::simd {

/// o[j] = max(o[0..j]) in place (a running maximum over uint32), 16 lanes at a time where AVX-512 is
/// there, the tail scalar. Exact; any n.
inline void running_max_u32(std::uint32_t* o, std::size_t n) {
  std::size_t j = 0;
  std::uint32_t running = 0;
#if defined(__AVX512F__)
  const __m512i zero = _mm512_setzero_si512(), last = _mm512_set1_epi32(15);
  __m512i carry = zero;
  for (; j + 16 <= n; j += 16) {
    __m512i v = _mm512_loadu_si512(o + j);
    v = _mm512_max_epu32(v, _mm512_alignr_epi32(v, zero, 15));
    v = _mm512_max_epu32(v, _mm512_alignr_epi32(v, zero, 14));
    v = _mm512_max_epu32(v, _mm512_alignr_epi32(v, zero, 12));
    v = _mm512_max_epu32(v, _mm512_alignr_epi32(v, zero, 8));
    v = _mm512_max_epu32(v, carry);
    _mm512_storeu_si512(o + j, v);
    carry = _mm512_permutexvar_epi32(last, v);
  }
  if (j > 0) running = o[j - 1];
#endif
  for (; j < n; ++j) o[j] = running = std::max(running, o[j]);
}

/// Where the target has AVX-512 and `Batch` (an xsimd batch of doubles) has 8 lanes: stores the 8
/// lanes of v, each in [0, 2^32), truncated to uint32 into n[0..8) (32-byte aligned), and returns
/// true. Otherwise stores nothing and returns false (the caller converts through memory).
template <class Batch>
inline bool store_truncated_u32x8([[maybe_unused]] const Batch& v, [[maybe_unused]] std::uint32_t* n) {
#if defined(__AVX512F__)
  if constexpr (Batch::size == 8) {
    _mm256_store_si256(reinterpret_cast<__m256i*>(n), _mm512_cvttpd_epu32(v));
    return true;
  }
#endif
  return false;
}

/// Copy counts from a nondecreasing count N, 8 particles at a time where AVX-512VL is there:
/// while i + 8 <= i1, fill(i, v) writes N(i .. i + 7) into v (8 uint32, 32-byte aligned);
/// c[i + l] = N(i + l) - N(i + l - 1) (with N(i0 - 1) = `previous`). Advances i and `previous`,
/// returns how many of the differences are nonzero. Without AVX-512VL it does nothing and returns 0
/// (the caller's scalar loop does the work). Exact.
template <class Fill>
inline std::size_t adjacent_differences_u32x8([[maybe_unused]] Fill&& fill, [[maybe_unused]] std::size_t& i,
                                              [[maybe_unused]] std::size_t i1, [[maybe_unused]] std::uint32_t* c,
                                              [[maybe_unused]] std::uint32_t& previous,
                                              [[maybe_unused]] std::uint32_t* v) {
  std::size_t k = 0;
#if defined(__AVX512F__) && defined(__AVX512VL__)
  // The differences in one register: N shifted up one lane with the previous N in lane 0.
  __m256i before = _mm256_set1_epi32(static_cast<int>(previous));
  for (; i + 8 <= i1; i += 8) {
    fill(i, v);
    const __m256i now = _mm256_load_si256(reinterpret_cast<const __m256i*>(v));
    const __m256i shifted = _mm256_alignr_epi32(now, before, 7);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(c + i), _mm256_sub_epi32(now, shifted));
    k += static_cast<std::size_t>(__builtin_popcount(_mm256_cmpneq_epu32_mask(now, shifted)));
    before = now;
  }
  previous = static_cast<std::uint32_t>(_mm256_extract_epi32(before, 7));
#endif
  return k;
}

}  // namespace bmm::simd
