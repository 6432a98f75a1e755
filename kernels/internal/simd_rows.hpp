#pragma once
// Private to the kernels layer: W row-major quaternion records (w, x, y, z, w, x, ...: a numpy (N, 4)
// array) to and from the four registers of their components, in lane order (lane j = record j), by
// register shuffles where the target has them (AVX-512, AVX2, SSE2, NEON) and through a small
// aligned buffer otherwise. Exact copies: every kernel that reads rows through load_rows computes on
// the same lane values as its structure-of-arrays twin, so the two give the same bits.
#include "bmm/kernels/quaternion_batch.hpp"

#include "simd_block.hpp"

#include <array>
#include <cstddef>

#if defined(__AVX__) || defined(__SSE2__)
#include <immintrin.h>
#endif
#if defined(__ARM_NEON)
#include <arm_neon.h>
#endif

namespace bmm::simd {

template <class T>
using Components = std::array<Batch<T>, 4>;

namespace detail {

template <class T>
inline Components<T> load_rows_buffered(const T* rows) {
  constexpr std::size_t W = Batch<T>::size;
  alignas(64) T c[4][W];
  for (std::size_t j = 0; j < W; ++j)
    for (std::size_t k = 0; k < 4; ++k) c[k][j] = rows[4 * j + k];
  return {Batch<T>::load_aligned(c[0]), Batch<T>::load_aligned(c[1]), Batch<T>::load_aligned(c[2]),
          Batch<T>::load_aligned(c[3])};
}

template <class T>
inline void store_rows_buffered(const Components<T>& q, T* rows) {
  constexpr std::size_t W = Batch<T>::size;
  alignas(64) T c[4][W];
  for (std::size_t k = 0; k < 4; ++k) q[k].store_aligned(c[k]);
  for (std::size_t j = 0; j < W; ++j)
    for (std::size_t k = 0; k < 4; ++k) rows[4 * j + k] = c[k][j];
}

}  // namespace detail

/// The components of the W records at rows[0 .. 4W) (any alignment).
template <class T>
inline Components<T> load_rows(const T* rows) {
  constexpr std::size_t W = Batch<T>::size;
#if defined(__AVX512F__)
  if constexpr (W * sizeof(T) == 64) {
    if constexpr (sizeof(T) == 8) {  // records (0, 2), (1, 3), (4, 6), (5, 7) per register, then
                                     // a 4 x 4 transpose per half-register pair
      const auto pair = [rows](int a, int b) {
        return _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(rows + 4 * a)), _mm256_loadu_pd(rows + 4 * b), 1);
      };
      const __m512d r0 = pair(0, 2), r1 = pair(1, 3), r2 = pair(4, 6), r3 = pair(5, 7);
      const __m512d wy01 = _mm512_unpacklo_pd(r0, r1), xz01 = _mm512_unpackhi_pd(r0, r1);
      const __m512d wy45 = _mm512_unpacklo_pd(r2, r3), xz45 = _mm512_unpackhi_pd(r2, r3);
      return {Batch<T>(_mm512_shuffle_f64x2(wy01, wy45, 0x88)), Batch<T>(_mm512_shuffle_f64x2(xz01, xz45, 0x88)),
              Batch<T>(_mm512_shuffle_f64x2(wy01, wy45, 0xDD)), Batch<T>(_mm512_shuffle_f64x2(xz01, xz45, 0xDD))};
    } else {  // 4 registers of 4 records
      const __m512 r0 = _mm512_loadu_ps(rows), r1 = _mm512_loadu_ps(rows + 16);
      const __m512 r2 = _mm512_loadu_ps(rows + 32), r3 = _mm512_loadu_ps(rows + 48);
      const __m512i wx = _mm512_set_epi32(29, 25, 21, 17, 13, 9, 5, 1, 28, 24, 20, 16, 12, 8, 4, 0);
      const __m512i yz = _mm512_set_epi32(31, 27, 23, 19, 15, 11, 7, 3, 30, 26, 22, 18, 14, 10, 6, 2);
      const __m512 wx01 = _mm512_permutex2var_ps(r0, wx, r1), yz01 = _mm512_permutex2var_ps(r0, yz, r1);
      const __m512 wx23 = _mm512_permutex2var_ps(r2, wx, r3), yz23 = _mm512_permutex2var_ps(r2, yz, r3);
      return {Batch<T>(_mm512_shuffle_f32x4(wx01, wx23, 0x44)), Batch<T>(_mm512_shuffle_f32x4(wx01, wx23, 0xEE)),
              Batch<T>(_mm512_shuffle_f32x4(yz01, yz23, 0x44)), Batch<T>(_mm512_shuffle_f32x4(yz01, yz23, 0xEE))};
    }
  }
#endif
#if defined(__AVX__)
  if constexpr (W * sizeof(T) == 32) {
    if constexpr (sizeof(T) == 8) {  // one record per register: the 4 x 4 transpose
      const __m256d r0 = _mm256_loadu_pd(rows), r1 = _mm256_loadu_pd(rows + 4);
      const __m256d r2 = _mm256_loadu_pd(rows + 8), r3 = _mm256_loadu_pd(rows + 12);
      const __m256d wy01 = _mm256_unpacklo_pd(r0, r1), xz01 = _mm256_unpackhi_pd(r0, r1);
      const __m256d wy23 = _mm256_unpacklo_pd(r2, r3), xz23 = _mm256_unpackhi_pd(r2, r3);
      return {Batch<T>(_mm256_permute2f128_pd(wy01, wy23, 0x20)), Batch<T>(_mm256_permute2f128_pd(xz01, xz23, 0x20)),
              Batch<T>(_mm256_permute2f128_pd(wy01, wy23, 0x31)), Batch<T>(_mm256_permute2f128_pd(xz01, xz23, 0x31))};
    } else {  // records j and j + 4 in the two halves of register j, then a 4 x 4 transpose per half
      const __m256 r0 = _mm256_loadu2_m128(rows + 16, rows), r1 = _mm256_loadu2_m128(rows + 20, rows + 4);
      const __m256 r2 = _mm256_loadu2_m128(rows + 24, rows + 8), r3 = _mm256_loadu2_m128(rows + 28, rows + 12);
      const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);
      const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
      const __m256d d0 = _mm256_castps_pd(t0), d1 = _mm256_castps_pd(t1), d2 = _mm256_castps_pd(t2),
                    d3 = _mm256_castps_pd(t3);
      return {Batch<T>(_mm256_castpd_ps(_mm256_unpacklo_pd(d0, d2))), Batch<T>(_mm256_castpd_ps(_mm256_unpackhi_pd(d0, d2))),
              Batch<T>(_mm256_castpd_ps(_mm256_unpacklo_pd(d1, d3))), Batch<T>(_mm256_castpd_ps(_mm256_unpackhi_pd(d1, d3)))};
    }
  }
#endif
#if defined(__SSE2__)
  if constexpr (W * sizeof(T) == 16) {
    if constexpr (sizeof(T) == 8) {
      const __m128d wx0 = _mm_loadu_pd(rows), yz0 = _mm_loadu_pd(rows + 2);
      const __m128d wx1 = _mm_loadu_pd(rows + 4), yz1 = _mm_loadu_pd(rows + 6);
      return {Batch<T>(_mm_unpacklo_pd(wx0, wx1)), Batch<T>(_mm_unpackhi_pd(wx0, wx1)),
              Batch<T>(_mm_unpacklo_pd(yz0, yz1)), Batch<T>(_mm_unpackhi_pd(yz0, yz1))};
    } else {
      const __m128 r0 = _mm_loadu_ps(rows), r1 = _mm_loadu_ps(rows + 4);
      const __m128 r2 = _mm_loadu_ps(rows + 8), r3 = _mm_loadu_ps(rows + 12);
      const __m128d t0 = _mm_castps_pd(_mm_unpacklo_ps(r0, r1)), t1 = _mm_castps_pd(_mm_unpackhi_ps(r0, r1));
      const __m128d t2 = _mm_castps_pd(_mm_unpacklo_ps(r2, r3)), t3 = _mm_castps_pd(_mm_unpackhi_ps(r2, r3));
      return {Batch<T>(_mm_castpd_ps(_mm_unpacklo_pd(t0, t2))), Batch<T>(_mm_castpd_ps(_mm_unpackhi_pd(t0, t2))),
              Batch<T>(_mm_castpd_ps(_mm_unpacklo_pd(t1, t3))), Batch<T>(_mm_castpd_ps(_mm_unpackhi_pd(t1, t3)))};
    }
  }
#endif
#if defined(__ARM_NEON) && defined(__aarch64__)
  if constexpr (W * sizeof(T) == 16) {
    if constexpr (sizeof(T) == 8) {
      const float64x2x4_t r = vld4q_f64(rows);
      return {Batch<T>(r.val[0]), Batch<T>(r.val[1]), Batch<T>(r.val[2]), Batch<T>(r.val[3])};
    } else {
      const float32x4x4_t r = vld4q_f32(rows);
      return {Batch<T>(r.val[0]), Batch<T>(r.val[1]), Batch<T>(r.val[2]), Batch<T>(r.val[3])};
    }
  }
#endif
  return detail::load_rows_buffered<T>(rows);
}

/// Writes the W records of the components q to rows[0 .. 4W) (any alignment): load_rows' inverse.
template <class T>
inline void store_rows(const Components<T>& q, T* rows) {
  constexpr std::size_t W = Batch<T>::size;
#if defined(__AVX512F__)
  if constexpr (W * sizeof(T) == 64) {
    if constexpr (sizeof(T) == 8) {  // w|x and y|z of 4 records each, then 2 records per register
      const __m512d wx01 = _mm512_shuffle_f64x2(q[0], q[1], 0x44), wx23 = _mm512_shuffle_f64x2(q[0], q[1], 0xEE);
      const __m512d yz01 = _mm512_shuffle_f64x2(q[2], q[3], 0x44), yz23 = _mm512_shuffle_f64x2(q[2], q[3], 0xEE);
      const __m512i first = _mm512_set_epi64(13, 9, 5, 1, 12, 8, 4, 0), second = _mm512_set_epi64(15, 11, 7, 3, 14, 10, 6, 2);
      _mm512_storeu_pd(rows, _mm512_permutex2var_pd(wx01, first, yz01));
      _mm512_storeu_pd(rows + 8, _mm512_permutex2var_pd(wx01, second, yz01));
      _mm512_storeu_pd(rows + 16, _mm512_permutex2var_pd(wx23, first, yz23));
      _mm512_storeu_pd(rows + 24, _mm512_permutex2var_pd(wx23, second, yz23));
    } else {  // w|x and y|z of 8 records each, then 4 records per register
      const __m512 wx01 = _mm512_shuffle_f32x4(q[0], q[1], 0x44), wx23 = _mm512_shuffle_f32x4(q[0], q[1], 0xEE);
      const __m512 yz01 = _mm512_shuffle_f32x4(q[2], q[3], 0x44), yz23 = _mm512_shuffle_f32x4(q[2], q[3], 0xEE);
      const __m512i first = _mm512_set_epi32(27, 19, 11, 3, 26, 18, 10, 2, 25, 17, 9, 1, 24, 16, 8, 0);
      const __m512i second = _mm512_set_epi32(31, 23, 15, 7, 30, 22, 14, 6, 29, 21, 13, 5, 28, 20, 12, 4);
      _mm512_storeu_ps(rows, _mm512_permutex2var_ps(wx01, first, yz01));
      _mm512_storeu_ps(rows + 16, _mm512_permutex2var_ps(wx01, second, yz01));
      _mm512_storeu_ps(rows + 32, _mm512_permutex2var_ps(wx23, first, yz23));
      _mm512_storeu_ps(rows + 48, _mm512_permutex2var_ps(wx23, second, yz23));
    }
    return;
  }
#endif
#if defined(__AVX__)
  if constexpr (W * sizeof(T) == 32) {
    if constexpr (sizeof(T) == 8) {
      const __m256d wy01 = _mm256_permute2f128_pd(q[0], q[2], 0x20), wy23 = _mm256_permute2f128_pd(q[0], q[2], 0x31);
      const __m256d xz01 = _mm256_permute2f128_pd(q[1], q[3], 0x20), xz23 = _mm256_permute2f128_pd(q[1], q[3], 0x31);
      _mm256_storeu_pd(rows, _mm256_unpacklo_pd(wy01, xz01));
      _mm256_storeu_pd(rows + 4, _mm256_unpackhi_pd(wy01, xz01));
      _mm256_storeu_pd(rows + 8, _mm256_unpacklo_pd(wy23, xz23));
      _mm256_storeu_pd(rows + 12, _mm256_unpackhi_pd(wy23, xz23));
    } else {  // a 4 x 4 transpose per half: records j | j + 4 in register j
      const __m256d w = _mm256_castps_pd(q[0]), x = _mm256_castps_pd(q[1]);
      const __m256d y = _mm256_castps_pd(q[2]), z = _mm256_castps_pd(q[3]);
      const __m256 t0 = _mm256_castpd_ps(_mm256_unpacklo_pd(w, x)), t2 = _mm256_castpd_ps(_mm256_unpackhi_pd(w, x));
      const __m256 t1 = _mm256_castpd_ps(_mm256_unpacklo_pd(y, z)), t3 = _mm256_castpd_ps(_mm256_unpackhi_pd(y, z));
      const __m256 u01 = _mm256_unpacklo_ps(t0, t1), v01 = _mm256_unpackhi_ps(t0, t1);
      const __m256 u23 = _mm256_unpacklo_ps(t2, t3), v23 = _mm256_unpackhi_ps(t2, t3);
      _mm256_storeu2_m128(rows + 16, rows, _mm256_unpacklo_ps(u01, v01));
      _mm256_storeu2_m128(rows + 20, rows + 4, _mm256_unpackhi_ps(u01, v01));
      _mm256_storeu2_m128(rows + 24, rows + 8, _mm256_unpacklo_ps(u23, v23));
      _mm256_storeu2_m128(rows + 28, rows + 12, _mm256_unpackhi_ps(u23, v23));
    }
    return;
  }
#endif
#if defined(__SSE2__)
  if constexpr (W * sizeof(T) == 16) {
    if constexpr (sizeof(T) == 8) {
      _mm_storeu_pd(rows, _mm_unpacklo_pd(q[0], q[1]));
      _mm_storeu_pd(rows + 2, _mm_unpacklo_pd(q[2], q[3]));
      _mm_storeu_pd(rows + 4, _mm_unpackhi_pd(q[0], q[1]));
      _mm_storeu_pd(rows + 6, _mm_unpackhi_pd(q[2], q[3]));
    } else {
      const __m128d w = _mm_castps_pd(q[0]), x = _mm_castps_pd(q[1]);
      const __m128d y = _mm_castps_pd(q[2]), z = _mm_castps_pd(q[3]);
      const __m128 t0 = _mm_castpd_ps(_mm_unpacklo_pd(w, x)), t2 = _mm_castpd_ps(_mm_unpackhi_pd(w, x));
      const __m128 t1 = _mm_castpd_ps(_mm_unpacklo_pd(y, z)), t3 = _mm_castpd_ps(_mm_unpackhi_pd(y, z));
      const __m128 u01 = _mm_unpacklo_ps(t0, t1), v01 = _mm_unpackhi_ps(t0, t1);
      const __m128 u23 = _mm_unpacklo_ps(t2, t3), v23 = _mm_unpackhi_ps(t2, t3);
      _mm_storeu_ps(rows, _mm_unpacklo_ps(u01, v01));
      _mm_storeu_ps(rows + 4, _mm_unpackhi_ps(u01, v01));
      _mm_storeu_ps(rows + 8, _mm_unpacklo_ps(u23, v23));
      _mm_storeu_ps(rows + 12, _mm_unpackhi_ps(u23, v23));
    }
    return;
  }
#endif
#if defined(__ARM_NEON) && defined(__aarch64__)
  if constexpr (W * sizeof(T) == 16) {
    if constexpr (sizeof(T) == 8) {
      vst4q_f64(rows, float64x2x4_t{{q[0], q[1], q[2], q[3]}});
    } else {
      vst4q_f32(rows, float32x4x4_t{{q[0], q[1], q[2], q[3]}});
    }
    return;
  }
#endif
  detail::store_rows_buffered<T>(q, rows);
}

/// Runs `kernel(const Components<T>& q, std::array<Batch<T>, NOut>& out)` over the n records at
/// rows[0 .. 4n): whole registers straight from memory, then the n % W remaining records through a
/// local copy padded with identity records (1, 0, 0, 0), so the tail takes the same instructions as
/// the body (for_each_block's rule for row-major input).
template <class T, std::size_t NOut, class Kernel>
inline void for_each_row_block(std::size_t n, const T* rows, const std::array<T*, NOut>& out, Kernel&& kernel) {
  using B = Batch<T>;
  constexpr std::size_t W = B::size;
  std::array<B, NOut> y;
  std::size_t i = 0;
  for (; i + W <= n; i += W) {
    kernel(load_rows<T>(rows + 4 * i), y);
    for (std::size_t k = 0; k < NOut; ++k) y[k].store_unaligned(out[k] + i);
  }
  if (i == n) return;
  const std::size_t r = n - i;
  alignas(64) T padded[4 * W];
  for (std::size_t j = 0; j < 4 * W; ++j) padded[j] = j < 4 * r ? rows[4 * i + j] : T(j % 4 == 0);
  kernel(load_rows<T>(padded), y);
  alignas(64) T buffer_out[W];
  for (std::size_t k = 0; k < NOut; ++k) {
    y[k].store_aligned(buffer_out);
    for (std::size_t j = 0; j < r; ++j) out[k][i + j] = buffer_out[j];
  }
}

/// Lanes whose |q|^2 lies in [kUnitBandLow, kUnitBandHigh] (quaternion_batch.hpp), false for NaN
/// and infinity. Double: |q|^2 in double, error <= 4 eps, inside the band's 1e-12 margin. Float:
/// |q|^2 in float (error <= 2.4e-7) against the band narrowed by 1e-6 at each end, so a lane it
/// accepts is in the band; a float row within 1e-6 of the band's edges may be refused (the callers
/// then check the rows one by one).
template <class T>
inline typename Batch<T>::batch_bool_type unit_band(const Components<T>& q) {
  using B = Batch<T>;
  const B n2 = xsimd::fma(q[3], q[3], xsimd::fma(q[2], q[2], xsimd::fma(q[1], q[1], q[0] * q[0])));
  if constexpr (sizeof(T) == 8) {
    return (n2 >= B(kUnitBandLow)) && (n2 <= B(kUnitBandHigh));
  } else {
    return (n2 >= B(static_cast<float>(kUnitBandLow + 1e-6))) && (n2 <= B(static_cast<float>(kUnitBandHigh - 1e-6)));
  }
}

}  // namespace bmm::simd
