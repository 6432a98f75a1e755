#pragma once
// Private: W-lane PCG32 generators in xsimd registers and the branch-free SIMD transforms built
// on them (uniforms, normals, uniform points on S^3). Used by models/src/sampling_simd.cpp; xsimd and
// the intrinsics stay in private headers and .cpp files.
//
// Generator. Lane j of Pcg32Batch(seed, first_stream) is exactly pcg-cpp's pcg32(seed,
// first_stream + j) (PCG XSH-RR 64/32: a 64-bit LCG per lane, state' = 6364136223846793005 state
// + inc, inc = 2 stream + 1, seeded as state0 = (seed + inc) 6364136223846793005 + inc, output
// rotr32(uint32(((s >> 18) ^ s) >> 27), s >> 59) of the state before the step). pcg32 drops the
// stream's top bit (inc = stream << 1 | 1), so streams are distinct modulo 2^63 only. Why pcg32
// and not pcg64 per lane: a 128-bit LCG multiply costs ~4 vector multiplies per step, the 64-bit
// one is one vpmullq on AVX-512; the lanes are independent streams of 2^64 period each.
//
// Transforms (their contracts; every function works lane by lane, no branch, no lane interplay):
//   bits52  = (a << 20) | (b >> 12), a then b two consecutive 32-bit outputs of the lane;
//   uniform = (2 k + 1) 2^-53 for k = bits52: exact (53 significant bits), in [2^-53, 1 - 2^-53],
//             so never 0 (log U finite) nor 1; the midpoint of one of 2^52 equal cells;
//   sincos_2pi(u) = (sin 2 pi u, cos 2 pi u) with an exact reduction in u and Cephes' polynomials
//             (~1 ulp; see the function);
//   normal  = Box-Muller on two uniforms u1, u2: sqrt(-2 log u1) (cos 2 pi u2, sin 2 pi u2), with
//             xsimd's log and sqrt (~1 ulp) and sincos_2pi; |z| <= sqrt(106 log 2) = 8.57.
//             Against std::log/std::sin/std::cos on the same bits: absolute error 8.9e-16 over
//             2^20 normals (SSE2 build), checked < 1e-14 in tests/test_simd_random.cpp;
//   sphere3 = a uniform point of S^3 from three uniforms (rho, u1, u2): (sqrt(rho) cos t1,
//             sqrt(rho) sin t1, sqrt(1 - rho) cos t2, sqrt(1 - rho) sin t2), t = 2 pi u. Exact in
//             law: for z ~ N(0, I_4), |z_1,2|^2 / |z|^2 ~ Beta(1, 1) = U(0, 1) independent of the two
//             angles, so this equals z / |z| in distribution with no log and no normal at all; 1 - rho
//             is exact (rho is a multiple of 2^-53).
#include <xsimd/xsimd.hpp>

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <type_traits>
#include <utility>

namespace bmm::simd {

inline constexpr std::uint64_t kPcg32Multiplier = 6364136223846793005ULL;

namespace detail {

/// x >> n lane by lane (n < 64 in every lane): one vpsrlvq on AVX2 / AVX-512, two psrlq on SSE2;
/// xsimd 8.1 only has a scalar per-lane loop for batch-by-batch shifts, kept as the fallback (NEON).
template <class A>
inline xsimd::batch<std::uint64_t, A> shift_right(const xsimd::batch<std::uint64_t, A>& x,
                                                  const xsimd::batch<std::uint64_t, A>& n) {
#if defined(__AVX512F__)
  if constexpr (std::is_base_of_v<xsimd::avx512f, A>) return _mm512_srlv_epi64(x, n);
#endif
#if defined(__AVX2__)
  if constexpr (std::is_base_of_v<xsimd::avx2, A> && !std::is_base_of_v<xsimd::avx512f, A>)
    return _mm256_srlv_epi64(x, n);
#endif
#if defined(__SSE2__)
  // Two lanes: each shifted by its own count (psrlq takes one count for the register), then lane 0
  // of the first and lane 1 of the second.
  if constexpr (std::is_base_of_v<xsimd::sse2, A> && !std::is_base_of_v<xsimd::avx, A>) {
    const __m128d by_first = _mm_castsi128_pd(_mm_srl_epi64(x, n));
    const __m128d by_second = _mm_castsi128_pd(_mm_srl_epi64(x, _mm_unpackhi_epi64(n, n)));
    return _mm_castpd_si128(_mm_move_sd(by_second, by_first));
  }
#endif
  return x >> n;
}

/// x * m modulo 2^64 lane by lane, m the same in every lane. AVX-512 (x86-64-v4 has AVX512DQ): one
/// vpmullq. AVX2 and SSE2: the schoolbook product of 32-bit halves, lo(x) lo(m) + ((hi(x) lo(m) +
/// lo(x) hi(m)) << 32) modulo 2^64, three vpmuludq / pmuludq (xsimd 8.1 multiplies 64-bit lanes one
/// at a time there). Exact: the same bits as the scalar product.
template <class A>
inline xsimd::batch<std::uint64_t, A> multiply_low64(const xsimd::batch<std::uint64_t, A>& x, std::uint64_t m) {
#if defined(__AVX2__)
  if constexpr (std::is_base_of_v<xsimd::avx2, A> && !std::is_base_of_v<xsimd::avx512f, A>) {
    const __m256i m_lo = _mm256_set1_epi64x(static_cast<long long>(m & 0xffffffffULL));
    const __m256i m_hi = _mm256_set1_epi64x(static_cast<long long>(m >> 32));
    const __m256i low = _mm256_mul_epu32(x, m_lo);
    const __m256i cross = _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(x, 32), m_lo), _mm256_mul_epu32(x, m_hi));
    return _mm256_add_epi64(low, _mm256_slli_epi64(cross, 32));
  }
#endif
#if defined(__SSE2__)
  if constexpr (std::is_base_of_v<xsimd::sse2, A> && !std::is_base_of_v<xsimd::avx, A>) {
    const __m128i m_lo = _mm_set1_epi64x(static_cast<long long>(m & 0xffffffffULL));
    const __m128i m_hi = _mm_set1_epi64x(static_cast<long long>(m >> 32));
    const __m128i low = _mm_mul_epu32(x, m_lo);
    const __m128i cross = _mm_add_epi64(_mm_mul_epu32(_mm_srli_epi64(x, 32), m_lo), _mm_mul_epu32(x, m_hi));
    return _mm_add_epi64(low, _mm_slli_epi64(cross, 32));
  }
#endif
  return x * xsimd::batch<std::uint64_t, A>(m);
}

/// rotr32(x, r) in each 64-bit lane; x < 2^32 and r < 32 in every lane, result < 2^32.
template <class A>
inline xsimd::batch<std::uint64_t, A> rotate_right32(const xsimd::batch<std::uint64_t, A>& x,
                                                     const xsimd::batch<std::uint64_t, A>& r) {
#if defined(__AVX512F__)
  // One vprorvd: the low 32-bit half rotates by r, the high half (0) by 0.
  if constexpr (std::is_base_of_v<xsimd::avx512f, A>) return _mm512_rorv_epi32(x, r);
#endif
  // The 32-bit value doubled into a 64-bit lane: its bits r .. r + 31 are rotr32(x, r).
  using U = xsimd::batch<std::uint64_t, A>;
  return shift_right(x | (x << 32), r) & U(0xffffffffULL);
}

}  // namespace detail

/// W independent pcg32 streams, one per lane of a batch<uint64_t, A>.
template <class A = xsimd::default_arch>
class Pcg32Batch {
 public:
  using U64 = xsimd::batch<std::uint64_t, A>;
  static constexpr std::size_t width = U64::size;

  Pcg32Batch() = default;

  /// Lane j = pcg32(seed, first_stream + j) (stream numbers wrap modulo 2^64; pcg32 then uses
  /// them modulo 2^63).
  Pcg32Batch(std::uint64_t seed, std::uint64_t first_stream) {
    alignas(64) std::uint64_t state[width], increment[width];
    for (std::size_t j = 0; j < width; ++j) {
      increment[j] = ((first_stream + j) << 1) | 1u;
      state[j] = (seed + increment[j]) * kPcg32Multiplier + increment[j];
    }
    state_ = U64::load_aligned(state);
    increment_ = U64::load_aligned(increment);
  }

  /// The next 32-bit output of every lane, in the low half of each 64-bit lane (high half 0).
  U64 next32() {
    const U64 old = state_;
    state_ = detail::multiply_low64(old, kPcg32Multiplier) + increment_;
    const U64 xorshifted = (((old >> 18) ^ old) >> 27) & U64(0xffffffffULL);
    return detail::rotate_right32(xorshifted, old >> 59);
  }

  /// 52 random bits per lane from two consecutive outputs a, b: (a << 20) | (b >> 12).
  U64 next52() {
    const U64 a = next32();
    const U64 b = next32();
    return (a << 20) | (b >> 12);
  }

 private:
  U64 state_{};
  U64 increment_{};
};

/// (2 k + 1) 2^-53 for k < 2^52 in every lane: OR k into the mantissa of 1.0 (giving 1 + k 2^-52,
/// exact) and subtract 1 - 2^-53; the difference is representable, so the subtraction is exact.
template <class A>
inline xsimd::batch<double, A> uniform_from_bits52(const xsimd::batch<std::uint64_t, A>& k) {
  using U = xsimd::batch<std::uint64_t, A>;
  using D = xsimd::batch<double, A>;
  const D one_plus = xsimd::bitwise_cast<D>(k | U(0x3ff0000000000000ULL));
  return one_plus - D(1.0 - 0x1p-53);
}

/// One uniform in (0, 1) per lane (two generator steps).
template <class A>
inline xsimd::batch<double, A> uniform(Pcg32Batch<A>& rng) {
  return uniform_from_bits52<A>(rng.next52());
}

/// One coarser uniform per lane from a single generator step: (k + 1/2) 2^-32 + 2^-53 for the 32-bit
/// output k (bits52 = k << 20 | 2^19), the midpoint of one of 2^32 equal cells, on the 2^-53 grid (so
/// sincos_2pi's exact reduction holds) and in [2^-33, 1 - 2^-33]. For samplers whose law may be
/// discretized at 2^-32 per uniform in exchange for half the generator work.
template <class A>
inline xsimd::batch<double, A> uniform32(Pcg32Batch<A>& rng) {
  using U = xsimd::batch<std::uint64_t, A>;
  return uniform_from_bits52<A>((rng.next32() << 20) | U(0x80000ULL));
}

/// (sin 2 pi u, cos 2 pi u) for u in [0, 1] on the 2^-53 grid (every uniform above). The range
/// reduction is exact in u: k = nearest(4u), r = u - k/4 in [-1/8, 1/8] (exact: both are on the
/// 2^-53 grid and |r| <= 1/8), x = 2 pi r in [-pi/4, pi/4] (one rounding, <= 9e-17), then Cephes'
/// minimax polynomials for sin and cos on [-pi/4, pi/4] (~1 ulp) and the quadrant k mod 4 by
/// swap and sign. Cheaper than a general sincos (no Cody-Waite reduction, no large-argument path).
template <class A>
inline std::pair<xsimd::batch<double, A>, xsimd::batch<double, A>> sincos_2pi(const xsimd::batch<double, A>& u) {
  using D = xsimd::batch<double, A>;
  const D k = xsimd::nearbyint(D(4.0) * u);  // 0 .. 4
  const D x = D(2.0 * std::numbers::pi) * xsimd::fma(k, D(-0.25), u);
  const D z = x * x;
  D ps = D(1.58962301576546568060e-10);
  ps = xsimd::fma(ps, z, D(-2.50507477628578072866e-8));
  ps = xsimd::fma(ps, z, D(2.75573136213857245213e-6));
  ps = xsimd::fma(ps, z, D(-1.98412698295895385996e-4));
  ps = xsimd::fma(ps, z, D(8.33333333332211858878e-3));
  ps = xsimd::fma(ps, z, D(-1.66666666666666307295e-1));
  const D sin_x = xsimd::fma(x * z, ps, x);
  D pc = D(-1.13585365213876817300e-11);
  pc = xsimd::fma(pc, z, D(2.08757008419747316778e-9));
  pc = xsimd::fma(pc, z, D(-2.75573141792967388112e-7));
  pc = xsimd::fma(pc, z, D(2.48015872888517045348e-5));
  pc = xsimd::fma(pc, z, D(-1.38888888888730564116e-3));
  pc = xsimd::fma(pc, z, D(4.16666666666665929218e-2));
  const D cos_x = xsimd::fma(z * z, pc, xsimd::fma(z, D(-0.5), D(1.0)));
  // 2 pi u = k pi/2 + x: k = 1, 3 swap sin and cos; sin < 0 for k = 2, 3; cos < 0 for k = 1, 2.
  const auto odd = (k == D(1.0)) || (k == D(3.0));
  const D s = xsimd::select(odd, cos_x, sin_x), c = xsimd::select(odd, sin_x, cos_x);
  const auto sin_negative = (k > D(1.5)) && (k < D(3.5));
  const auto cos_negative = (k > D(0.5)) && (k < D(2.5));
  return {xsimd::select(sin_negative, -s, s), xsimd::select(cos_negative, -c, c)};
}

/// Box-Muller: two independent N(0, 1) per lane from two uniforms in (0, 1).
template <class A>
inline std::pair<xsimd::batch<double, A>, xsimd::batch<double, A>> box_muller(
    const xsimd::batch<double, A>& u1, const xsimd::batch<double, A>& u2) {
  using D = xsimd::batch<double, A>;
  const D radius = xsimd::sqrt(D(-2.0) * xsimd::log(u1));
  const auto [s, c] = sincos_2pi<A>(u2);
  return {radius * c, radius * s};
}

/// Two standard normals per lane (four generator steps: u1 then u2).
template <class A>
inline std::pair<xsimd::batch<double, A>, xsimd::batch<double, A>> normal_pair(Pcg32Batch<A>& rng) {
  const auto u1 = uniform(rng);
  const auto u2 = uniform(rng);
  return box_muller<A>(u1, u2);
}

/// A uniform point of S^3 in the factored form the samplers use: x = (sqrt(rho) cos1,
/// sqrt(rho) sin1, sqrt(1 - rho) cos2, sqrt(1 - rho) sin2). Keeping rho and the angles apart lets
/// a caller form x_i^2-weighted sums (rho cos1^2, ...) without any square root.
template <class A>
struct Sphere3Point {
  using D = xsimd::batch<double, A>;
  D rho, one_minus_rho, cos1, sin1, cos2, sin2;

  std::array<D, 4> coordinates() const {
    const D a = xsimd::sqrt(rho), b = xsimd::sqrt(one_minus_rho);
    return {a * cos1, a * sin1, b * cos2, b * sin2};
  }
};

/// The point from three uniforms rho, u1, u2 (see the file comment).
template <class A>
inline Sphere3Point<A> sphere3_from_uniforms(const xsimd::batch<double, A>& rho,
                                             const xsimd::batch<double, A>& u1,
                                             const xsimd::batch<double, A>& u2) {
  using D = xsimd::batch<double, A>;
  const auto [s1, c1] = sincos_2pi<A>(u1);
  const auto [s2, c2] = sincos_2pi<A>(u2);
  return {rho, D(1.0) - rho, c1, s1, c2, s2};
}

/// A uniform point of S^3 per lane (six generator steps: rho, u1, u2).
template <class A>
inline Sphere3Point<A> sphere3(Pcg32Batch<A>& rng) {
  const auto rho = uniform(rng);
  const auto u1 = uniform(rng);
  const auto u2 = uniform(rng);
  return sphere3_from_uniforms<A>(rho, u1, u2);
}

/// Bit j set iff lane j of `b` is true (movemask / the AVX-512 mask register itself).
template <class A>
inline std::uint32_t lane_bits(const xsimd::batch_bool<double, A>& b) {
  constexpr std::size_t W = xsimd::batch<double, A>::size;
#if defined(__AVX512F__)
  if constexpr (std::is_base_of_v<xsimd::avx512f, A>)
    return static_cast<std::uint32_t>(static_cast<__mmask8>(b));
#endif
#if defined(__AVX__)
  if constexpr (std::is_base_of_v<xsimd::avx, A> && !std::is_base_of_v<xsimd::avx512f, A>)
    return static_cast<std::uint32_t>(_mm256_movemask_pd(b));
#endif
#if defined(__SSE2__)
  if constexpr (std::is_base_of_v<xsimd::sse2, A> && !std::is_base_of_v<xsimd::avx, A>)
    return static_cast<std::uint32_t>(_mm_movemask_pd(b));
#endif
  alignas(64) bool lanes[W];
  b.store_aligned(lanes);
  std::uint32_t bits = 0;
  for (std::size_t j = 0; j < W; ++j) bits |= static_cast<std::uint32_t>(lanes[j]) << j;
  return bits;
}

/// Whether compress_store<A> is an in-register compress and one full-width store (AVX-512, AVX2 and
/// SSE2 builds, A that arch); otherwise (NEON) it goes lane by lane through a buffer.
template <class A>
inline constexpr bool has_compress_store =
#if defined(__AVX512F__)
    std::is_base_of_v<xsimd::avx512f, A> ||
#endif
#if defined(__AVX2__)
    std::is_base_of_v<xsimd::avx2, A> ||
#endif
#if defined(__SSE2__)
    (std::is_base_of_v<xsimd::sse2, A> && !std::is_base_of_v<xsimd::avx, A>) ||
#endif
    false;

namespace detail {

/// For the AVX2 compress of four doubles: per lane mask, the 32-bit indices (vpermd) that move the
/// set lanes, in order, to the front; per count of set lanes, the AND mask that zeroes the rest.
struct Compress4Table {
  alignas(32) std::int32_t index[16][8];
  alignas(32) std::int64_t keep[5][4];
};

constexpr Compress4Table make_compress4_table() {
  Compress4Table t{};
  for (int mask = 0; mask < 16; ++mask) {
    int k = 0;
    for (int j = 0; j < 4; ++j)
      if ((mask >> j) & 1) {
        t.index[mask][2 * k] = 2 * j;
        t.index[mask][2 * k + 1] = 2 * j + 1;
        ++k;
      }
    for (; k < 4; ++k) t.index[mask][2 * k] = t.index[mask][2 * k + 1] = 0;
  }
  for (int n = 0; n <= 4; ++n)
    for (int j = 0; j < 4; ++j) t.keep[n][j] = j < n ? -1 : 0;
  return t;
}

inline constexpr Compress4Table kCompress4 = make_compress4_table();

}  // namespace detail

/// Writes the lanes of `x` whose bit is set in `lanes` (bit j = lane j; bits >= W ignored) to
/// dst[0], dst[1], ... in lane order, and 0 to the rest of dst[0..W): all W doubles at dst must be
/// writable. The values are copied bit for bit. AVX-512: one vcompresspd (zero-masked); AVX2: one
/// vpermd from a 16-entry table and an AND; SSE2: a lane move; each then one unaligned full-width
/// store. Elsewhere lane by lane.
template <class A>
inline void compress_store(const xsimd::batch<double, A>& x, std::uint32_t lanes, double* dst) {
  constexpr std::size_t W = xsimd::batch<double, A>::size;
#if defined(__AVX512F__)
  if constexpr (std::is_base_of_v<xsimd::avx512f, A>) {
    _mm512_storeu_pd(dst, _mm512_maskz_compress_pd(static_cast<__mmask8>(lanes), x));
    return;
  }
#endif
#if defined(__AVX2__)
  if constexpr (std::is_base_of_v<xsimd::avx2, A> && !std::is_base_of_v<xsimd::avx512f, A>) {
    const std::uint32_t m = lanes & 15u;
    const __m256i index = _mm256_load_si256(reinterpret_cast<const __m256i*>(detail::kCompress4.index[m]));
    const __m256i keep =
        _mm256_load_si256(reinterpret_cast<const __m256i*>(detail::kCompress4.keep[std::popcount(m)]));
    const __m256i moved = _mm256_permutevar8x32_epi32(_mm256_castpd_si256(x), index);
    _mm256_storeu_pd(dst, _mm256_castsi256_pd(_mm256_and_si256(moved, keep)));
    return;
  }
#endif
#if defined(__SSE2__)
  if constexpr (std::is_base_of_v<xsimd::sse2, A> && !std::is_base_of_v<xsimd::avx, A>) {
    const __m128d zero = _mm_setzero_pd();
    __m128d packed = x;                                          // 3: both lanes
    if ((lanes & 3u) == 1u) packed = _mm_move_sd(zero, x);       // (x0, 0)
    if ((lanes & 3u) == 2u) packed = _mm_unpackhi_pd(x, zero);   // (x1, 0)
    if ((lanes & 3u) == 0u) packed = zero;
    _mm_storeu_pd(dst, packed);
    return;
  }
#endif
  alignas(64) double buffer[W];
  x.store_aligned(buffer);
  std::size_t k = 0;
  for (std::size_t j = 0; j < W; ++j)
    if ((lanes >> j) & 1u) dst[k++] = buffer[j];
  for (; k < W; ++k) dst[k] = 0;
}

}  // namespace bmm::simd
