// SIMD body of the batch Bingham-mixture log-density (formula, log-sum-exp scheme and numeric
// contract in bmm/kernels/mixture_kernel.hpp).

#include "bmm/kernels/mixture_kernel.hpp"

#include "simd_block.hpp"

#include <tbb/parallel_for.h>

#include <type_traits>
#include <utility>

namespace bmm::BMM_SIMD_NS {
namespace {

/// 2^x for x <= 0 (larger x is never needed: the log-sum-exp exponentiates only e_i - M and the
/// rescale M - M', both <= 0, in base 2). x = k + f with k = round(x), |f| <= 1/2, both exact; 2^f by a minimax polynomial
/// (Remez, relative error weight; degree 6 in float, 1.9e-9 before rounding the coefficients;
/// degree 11 in double, 3.1e-18), then k added to the exponent bits. No division (xsimd 8.1's
/// double exp has one) and, the argument being in base 2 already, no Cody-Waite reduction: 6 + 6
/// operations per float register, 11 + 6 per double register. Relative error ~1 ulp. Arguments
/// below the clamp (-124 float, -1020 double) give 2^clamp (~5e-38, ~9e-308) instead of a smaller
/// number: an absolute error below that, next to the sum s >= 1 it is added to; the clamp also
/// keeps p 2^k a normal number (p in [0.70, 1.42]).
template <class T>
struct Exp2Constants;
template <>
struct Exp2Constants<float> {
  static constexpr float clamp = -124.0f;
  static constexpr float shifter = 0x1.8p23f;  // x + 1.5 2^23 is x rounded to an integer, in the low bits
  static constexpr int mantissa_bits = 23;
  static constexpr std::array<float, 7> poly = {1.000000000554166299f, 0.6931472057372526754f,
                                                0.2402264689063957213f, 0.05550328776997663764f,
                                                0.009618488956522791571f, 0.001339993120947414049f,
                                                0.0001534581215874018248f};
};
template <>
struct Exp2Constants<double> {
  static constexpr double clamp = -1020.0;
  static constexpr double shifter = 0x1.8p52;
  static constexpr int mantissa_bits = 52;
  static constexpr std::array<double, 12> poly = {
      0.9999999999999999971003972,   0.6931471805599453304614444,    0.240226506959101562045905,
      0.05550410866481992148303131,  0.009618129107588335083319305,  0.001333355814678995032250283,
      0.0001540353046251461302564579, 0.0000152527334899608046001473, 0.000001321543308959462903693711,
      1.017819803332852766155962e-7, 7.074105626245659370846213e-9,  4.435280944610336161055447e-10};
};

template <class T>
inline simd::Batch<T> exp2_nonpositive(simd::Batch<T> x) {
  using B = simd::Batch<T>;
  using C = Exp2Constants<T>;
  using I = xsimd::batch<xsimd::as_integer_t<T>>;
  x = xsimd::max(x, B(C::clamp));
  // k = round(x) without a float-to-int conversion (xsimd 8.1 converts double to int64 lane by
  // lane): j = x + 1.5 2^m holds k in its low mantissa bits, k = j - 1.5 2^m exactly, and
  // bits(j) << m is k << m because bits(1.5 2^m) << m is 0.
  const B j = x + B(C::shifter);
  const B f = x - (j - B(C::shifter));
  constexpr std::size_t degree = C::poly.size() - 1;
  B p(C::poly[degree]);
  [&]<std::size_t... i>(std::index_sequence<i...>) {
    ((p = xsimd::fma(p, f, B(C::poly[degree - 1 - i]))), ...);
  }(std::make_index_sequence<degree>{});
  return xsimd::bitwise_cast<B>(xsimd::bitwise_cast<I>(p) + (xsimd::bitwise_cast<I>(j) << C::mantissa_bits));
}

/// Component coefficients as raw pointers.
template <class T>
struct Components {
  std::array<const T*, 10> c;
  const T* offset;
  std::size_t n;
};

/// Components per pass of evaluate(): the exponents of one chunk are kept on the stack (32
/// registers, 2 KB) between the two passes.
constexpr std::size_t kComponentChunk = 32;

/// log BMM on one register of particles, in base 2 (the coefficients are log2(e) times those of
/// log BMM, see mixture_kernel.hpp, so e_i and M are log2 of the terms):
///
///   for each chunk of <= 32 components:  pass 1: e_i = sum_k c_ik mono_k + o_i, M_c = max_i e_i;
///     M' = max(M, M_c), s = s 2^(M - M'), then pass 2: s += sum_i 2^(e_i - M'), M = M'.
///   log BMM = ln2 M + log s.
///
/// The 10 monomials of the particle (w^2, x^2, y^2, z^2, 2wx, 2wy, 2wz, 2xy, 2xz, 2yz) are formed
/// once, so a component's quadratic form is 10 fused multiply-adds with its coefficients
/// broadcast straight from memory. Within a chunk, every 2^(e_i - M') is independent of the others
/// (the online one-pass form chains each exp to the running maximum), which lets the core overlap
/// the exps of many components, for the price of a 2 KB stack buffer. Lane j of the output
/// depends on lane j of the input only, by the same instructions in the body and the padded tail,
/// so results do not depend on how the particles are cut into ranges.
template <class T>
inline simd::Batch<T> evaluate(const Components<T>& k, const simd::Batch<T>& w, const simd::Batch<T>& x,
                               const simd::Batch<T>& y, const simd::Batch<T>& z) {
  using B = simd::Batch<T>;
  constexpr std::size_t W = B::size;
  const B w2 = w + w, x2 = x + x, y2 = y + y;  // doubling is exact
  const B mono[10] = {w * w, x * x, y * y, z * z, w2 * x, w2 * y, w2 * z, x2 * y, x2 * z, y2 * z};
  alignas(64) T e[kComponentChunk * W];
  B M(-std::numeric_limits<T>::infinity());
  B s(T(0));
  for (std::size_t begin = 0; begin < k.n; begin += kComponentChunk) {
    const std::size_t end = std::min(k.n, begin + kComponentChunk);
    B top(-std::numeric_limits<T>::infinity());
    for (std::size_t i = begin; i < end; ++i) {
      B v = xsimd::fma(B(k.c[0][i]), mono[0], B(k.offset[i]));
      for (std::size_t j = 1; j < 10; ++j) v = xsimd::fma(B(k.c[j][i]), mono[j], v);
      v.store_aligned(e + (i - begin) * W);
      top = xsimd::max(top, v);
    }
    const B next = xsimd::max(M, top);
    if (begin > 0) s *= exp2_nonpositive<T>(M - next);  // rescale the earlier chunks' sum
    M = next;
    for (std::size_t i = begin; i < end; ++i) s += exp2_nonpositive<T>(B::load_aligned(e + (i - begin) * W) - M);
  }
  // log BMM = ln2 log2 BMM = ln2 M + log s, s >= 1 (the largest term is 2^0 = 1 exactly).
  return xsimd::fma(M, B(T(0.693147180559945309417232121458176568)), xsimd::log(s));
}

/// Serial over [begin, end): whole registers, then a tail padded with the identity quaternion.
template <class T>
void evaluate_range(const Components<T>& k, const std::array<const T*, 4>& in, T* out, std::size_t begin,
                    std::size_t end) {
  using B = simd::Batch<T>;
  constexpr std::size_t W = B::size;
  std::size_t i = begin;
  for (; i + W <= end; i += W)
    evaluate<T>(k, B::load_unaligned(in[0] + i), B::load_unaligned(in[1] + i), B::load_unaligned(in[2] + i),
                B::load_unaligned(in[3] + i))
        .store_unaligned(out + i);
  if (i == end) return;
  const std::size_t rest = end - i;
  alignas(64) T buffer[4][W];
  alignas(64) T result[W];
  for (std::size_t c = 0; c < 4; ++c)
    for (std::size_t j = 0; j < W; ++j) buffer[c][j] = j < rest ? in[c][i + j] : T(c == 0 ? 1 : 0);
  evaluate<T>(k, B::load_aligned(buffer[0]), B::load_aligned(buffer[1]), B::load_aligned(buffer[2]),
              B::load_aligned(buffer[3]))
      .store_aligned(result);
  for (std::size_t j = 0; j < rest; ++j) out[i + j] = result[j];
}

/// The argument checks both public kernels share: equal sizes, `out` neither q's arrays nor partly
/// overlapping them; returns n.
template <class TIn, class TOut>
std::size_t checked_arguments(const char* f, const QuaternionSpan<TIn>& q, std::span<TOut> out) {
  const std::size_t n = simd::checked_size<TIn>(f, "q", q);
  simd::check_size(f, "out", out.size(), "q", n);
  const std::array<const TIn*, 4> in = {q.w.data(), q.x.data(), q.y.data(), q.z.data()};
  const std::array<const char*, 4> in_names = {"q.w", "q.x", "q.y", "q.z"};
  if constexpr (std::is_same_v<TIn, TOut>) {
    for (std::size_t c = 0; c < 4; ++c) {
      if (n > 0 && out.data() == in[c])
        throw std::invalid_argument(std::string("bmm::") + f + ": output 'out' is input '" + in_names[c] +
                                    "' (the log-density cannot be computed in place)");
      simd::check_overlap(f, "out", out.data(), in_names[c], in[c], n);
    }
  }
  return n;
}

/// The coefficient arrays as raw pointers, checked to have one length.
template <class T>
Components<T> checked_components(const char* f, const MixtureCoefficientsView<T>& coefficients) {
  Components<T> k;
  k.n = coefficients.size();
  k.offset = coefficients.offset.data();
  for (std::size_t j = 0; j < 10; ++j) {
    if (coefficients.c[j].size() != k.n)
      throw std::invalid_argument(std::string("bmm::") + f + ": coefficient array c[" + std::to_string(j) + "] has " +
                                  std::to_string(coefficients.c[j].size()) + " entries, expected " +
                                  std::to_string(k.n) + " (the number of offsets)");
    k.c[j] = coefficients.c[j].data();
  }
  return k;
}

}  // namespace

template <class T>
void mixture_log_density(const MixtureCoefficientsView<T>& coefficients, std::type_identity_t<QuaternionSpan<T>> q,
                         std::type_identity_t<std::span<T>> out) {
  constexpr const char* f = "mixture_log_density";
  const std::size_t n = checked_arguments<T, T>(f, q, out);
  const Components<T> k = checked_components<T>(f, coefficients);
  const std::array<const T*, 4> in = {q.w.data(), q.x.data(), q.y.data(), q.z.data()};
  if (n == 0) return;
  if (k.n == 0) {  // log of the empty sum
    std::fill(out.begin(), out.end(), -std::numeric_limits<T>::infinity());
    return;
  }
  if (n <= kMixtureParticleChunk) {
    evaluate_range<T>(k, in, out.data(), 0, n);
    return;
  }
  const std::size_t chunks = (n + kMixtureParticleChunk - 1) / kMixtureParticleChunk;
  tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t chunk) {
    const std::size_t begin = chunk * kMixtureParticleChunk;
    evaluate_range<T>(k, in, out.data(), begin, std::min(n, begin + kMixtureParticleChunk));
  });
}

void mixture_log_density_mixed(const MixtureCoefficientsView<float>& coefficients, QuaternionSpan<double> q,
                               std::span<double> out) {
  constexpr const char* f = "mixture_log_density_mixed";
  const std::size_t n = checked_arguments<double, double>(f, q, out);
  const Components<float> k = checked_components<float>(f, coefficients);
  if (n == 0) return;
  if (k.n == 0) {
    std::fill(out.begin(), out.end(), -std::numeric_limits<double>::infinity());
    return;
  }
  // One range: round its particles to float on the stack (a vectorized conversion loop), run the
  // float kernel, widen the results. Ranges are the same fixed chunks as the pure kernels'.
  constexpr std::size_t kSub = 512;  // 10 KB of stack per sub-range
  const auto range = [&](std::size_t begin, std::size_t end) {
    alignas(64) float buffer[4][kSub];
    alignas(64) float result[kSub];
    const std::array<const float*, 4> in = {buffer[0], buffer[1], buffer[2], buffer[3]};
    for (std::size_t b = begin; b < end; b += kSub) {
      const std::size_t m = std::min(kSub, end - b);
      for (std::size_t j = 0; j < m; ++j) buffer[0][j] = static_cast<float>(q.w[b + j]);
      for (std::size_t j = 0; j < m; ++j) buffer[1][j] = static_cast<float>(q.x[b + j]);
      for (std::size_t j = 0; j < m; ++j) buffer[2][j] = static_cast<float>(q.y[b + j]);
      for (std::size_t j = 0; j < m; ++j) buffer[3][j] = static_cast<float>(q.z[b + j]);
      evaluate_range<float>(k, in, result, 0, m);
      for (std::size_t j = 0; j < m; ++j) out[b + j] = static_cast<double>(result[j]);
    }
  };
  if (n <= kMixtureParticleChunk) {
    range(0, n);
    return;
  }
  const std::size_t chunks = (n + kMixtureParticleChunk - 1) / kMixtureParticleChunk;
  tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t chunk) {
    const std::size_t begin = chunk * kMixtureParticleChunk;
    range(begin, std::min(n, begin + kMixtureParticleChunk));
  });
}

template void mixture_log_density<float>(const MixtureCoefficientsView<float>&,
                                         std::type_identity_t<QuaternionSpan<float>>,
                                         std::type_identity_t<std::span<float>>);
template void mixture_log_density<double>(const MixtureCoefficientsView<double>&,
                                          std::type_identity_t<QuaternionSpan<double>>,
                                          std::type_identity_t<std::span<double>>);

}  // namespace bmm::BMM_SIMD_NS
