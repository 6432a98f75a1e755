#pragma once
// Batch Bingham-mixture log-density (paper eq. 5): for unit quaternions q = (w, x, y, z),
//
//   log BMM(q) = log sum_i alpha_i exp(q^T A_i q) / F_i = log sum_i exp(e_i(q)),
//   e_i(q)     = q^T A_i q + o_i,    o_i = log alpha_i - log F_i,
//
// with q^T A_i q expanded into the 10 monomials of bingham_kernel.hpp (w^2, x^2, y^2, z^2, 2wx,
// 2wy, 2wz, 2xy, 2xz, 2yz). Components are stored structure-of-arrays (one aligned array per
// monomial coefficient and one for the offsets), so the kernel broadcasts component i's 11 numbers
// and evaluates it on a whole register of particles. Components with alpha_i = 0 are not stored
// (MixtureCoefficients::add drops them); a uniform component has all ten coefficients 0 and
// o_i = log alpha_i - log(2 pi^2); a great circle (some k = 0) is an ordinary component.
//
// Log-sum-exp, blocked two-pass (per lane; chunks of up to 32 components):
//
//   pass 1 over a chunk: e_i = q^T A_i q + o_i and its maximum M_c;  M' = max(M, M_c), s = s exp(M - M');
//   pass 2 over the chunk: s += sum_i exp(e_i - M');  M = M'.          log BMM = M + log s,  s >= 1.
//
// Why this form: the plain two-pass form (max over all components, then sum of exp(e_i - max))
// evaluates every quadratic form twice or keeps all e_i; the one-pass online form (rescale s
// whenever a new maximum appears, one exp(-|e_i - m|) per component) needs no buffer but chains
// every exp to the running maximum, and the exps, the expensive part, then cannot overlap. Keeping
// one chunk's e_i (32 registers, 2 KB of stack) gives both: every quadratic form is evaluated
// once, the exps of a chunk are independent (so the kernel is bound by fused multiply-add
// throughput rather than by exp latency), and any number of components works, with one extra exp
// per chunk for the rescale.
// (The kernel runs this in base 2, on log2(e) e_i, so that the exponential is 2^x with an exact
// range reduction.) exp's argument is <= 0, so nothing overflows; terms below 2^-124 (float) or
// 2^-1020 (double) are replaced by that value, which changes s >= 1 by less than one rounding. No
// e_i is ever exponentiated on its own, so offsets far below the range of T's exp (alpha_i ~
// e^-10000) are exact: the result is then ~ -10000 + log of the rest.
// An empty mixture (no stored component) gives -inf, the log of the empty sum.
//
// Numeric contract of mixture_log_density (T = float or double, explicitly vectorized; SIMD code in
// mixture_kernel_simd.cpp), against mixture_log_density_reference (scalar double) on the same inputs:
//
//   |out - ref| <= eps_T * (4 sum_i p_i (sum_jk |A_i,jk| + |o_i|) + 2 |ref| + 3 N + 8),
//
// p_i = exp(e_i - ref) the component responsibilities at q (they sum to 1), N the number of stored
// components, eps_T the machine epsilon of T (1.19e-7 float, 2.22e-16 double), |q| <= 1.
// Why: each e_i carries the Bingham kernel's error (4 eps_T (sum |A_i| + |o_i|), bingham_kernel.hpp),
// and log-sum-exp passes a perturbation delta_i of e_i on as sum_i p_i delta_i; the exponential
// (~1 ulp, mixture_kernel_simd.cpp), xsimd's log and the accumulation of s cost a relative error of s of
// at most ~3 N eps_T (one rounding per term, per add and per rescale), i.e. an absolute one of the
// result; M + log s is rounded once more. So, as for one Bingham, the error is absolute and scales
// with the size of the terms near q. Measured maxima of |err| / (eps_T * scale) over the 21,180 points of
// tests/test_mixture_kernel.cpp (1, 5, 28, 40 components; concentrations log-uniform in [-1e4, -1];
// great circles and uniform components; offsets ~ -1e4 for some or all components; non-symmetric
// A; a quarter of the points within 1e-3 of a mode; n in {0, 1, 7, 15, 16, 17, 1003}): float 0.35,
// double 0.40, the same in the AVX-512 (FMA) and the SSE2 (BMM_NATIVE=OFF, no FMA) builds. The
// largest errors are where every offset is ~ -1e4: the result is then ~ -1e4 and its own rounding
// in T (3e-3 in float, 5e-12 in double absolute) dominates; elsewhere the ratio is below 0.11
// (float) and 0.31 (double), and the exp and the sum (the 3 N + 8 term) never dominate.
//
// Threads: TBB-parallel over fixed ranges of kMixtureParticleChunk particles (in the caller's
// task_arena); each output depends on its own input only, by the same instruction sequence in the
// body and in the padded tail, so results are bit-identical for any thread count,
// chunking or sub-range.
#include "bmm/kernels/bingham_kernel.hpp"
#include "bmm/kernels/soa.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace bmm {

/// Particles per TBB task of mixture_log_density (a multiple of every register width).
inline constexpr std::size_t kMixtureParticleChunk = 2048;

/// Read-only SoA view of a mixture's log-density coefficients, in base 2: c[k][i] = log2(e) times
/// coefficient k of component i (order and halved cross terms as in QuadraticFormCoefficients:
/// A_ww, A_xx, A_yy, A_zz, A_wx, A_wy, A_wz, A_xy, A_xz, A_yz), offset[i] = log2(e) (log alpha_i -
/// log F_i). The kernel works with log2 of the terms so that its exponential is a plain 2^x (see
/// mixture_kernel_simd.cpp); MixtureCoefficients::add does the scaling. All 11 arrays have one length,
/// the number of components (checked by the kernel).
template <class T>
struct MixtureCoefficientsView {
  std::array<std::span<const T>, 10> c;
  std::span<const T> offset;
  std::size_t size() const { return offset.size(); }
};

/// Owning SoA coefficient arrays, filled component by component: the 11 arrays live in one
/// 64-byte aligned buffer (array k at k * capacity). Plain data: safe to pass across the library
/// boundary; clear() + add() within the capacity do not allocate. A copy holds the source's
/// components only (not its capacity): copy construction allocates once, copy assignment only
/// when the source has more components than this capacity. A moved-from object is empty.
template <class T>
class MixtureCoefficients {
 public:
  /// log2(e): the stored coefficients are those of log2 BMM (see MixtureCoefficientsView).
  static constexpr double kLog2e = 1.442695040888963407359924681001892137;

  MixtureCoefficients() = default;
  MixtureCoefficients(const MixtureCoefficients& other) { assign(other); }
  MixtureCoefficients& operator=(const MixtureCoefficients& other) {
    if (this != &other) assign(other);
    return *this;
  }
  MixtureCoefficients(MixtureCoefficients&& other) noexcept
      : storage_(std::move(other.storage_)), size_(std::exchange(other.size_, 0)), capacity_(std::exchange(other.capacity_, 0)) {}
  MixtureCoefficients& operator=(MixtureCoefficients&& other) noexcept {
    storage_.swap(other.storage_);
    std::swap(size_, other.size_);
    std::swap(capacity_, other.capacity_);
    other.clear();
    return *this;
  }
  ~MixtureCoefficients() = default;

  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  std::size_t capacity() const { return capacity_; }
  void clear() { size_ = 0; }
  void reserve(std::size_t n) {
    if (n <= capacity_) return;
    AlignedVector<T> grown(11 * n);
    for (std::size_t k = 0; k < 11; ++k)
      std::copy_n(storage_.begin() + k * capacity_, size_, grown.begin() + k * n);
    storage_ = std::move(grown);
    capacity_ = n;
  }

  /// Appends the component exp(q^T A q + log_weight - log_F): A any finite 4 x 4 (symmetrized in
  /// double, then rounded once to T), log_F finite, log_weight finite or -inf. A component of
  /// log_weight -inf (alpha = 0) is dropped: returns false and stores nothing. Throws
  /// std::invalid_argument naming the offending value otherwise. Inline for the reason given in
  /// bingham_kernel.hpp (Eigen types and the library boundary).
  bool add(const Eigen::Matrix4d& A, double log_F, double log_weight) {
    if (std::isnan(log_weight) || log_weight == std::numeric_limits<double>::infinity())
      throw std::invalid_argument("bmm::MixtureCoefficients::add: log_weight = " + std::to_string(log_weight) +
                                  ", expected a finite value or -inf");
    const QuadraticFormCoefficients<double> k = QuadraticFormCoefficients<double>::from_parameter_matrix(A, log_F);
    if (log_weight == -std::numeric_limits<double>::infinity()) return false;
    if (size_ == capacity_) reserve(std::max<std::size_t>(4, 2 * capacity_));
    // Scaled to base 2 in double, then rounded once to T.
    for (std::size_t j = 0; j < 10; ++j) storage_[j * capacity_ + size_] = static_cast<T>(kLog2e * k.c[j]);
    storage_[10 * capacity_ + size_] = static_cast<T>(kLog2e * (log_weight - log_F));
    ++size_;
    return true;
  }

  MixtureCoefficientsView<T> view() const {
    MixtureCoefficientsView<T> v;
    const std::span<const T> all(storage_);
    for (std::size_t j = 0; j < 10; ++j) v.c[j] = all.subspan(j * capacity_, size_);
    v.offset = all.subspan(10 * capacity_, size_);
    return v;
  }
  operator MixtureCoefficientsView<T>() const { return view(); }

 private:
  /// The other's components, into this storage when they fit (else one allocation of their size).
  void assign(const MixtureCoefficients& other) {
    if (other.size_ > capacity_) {
      storage_ = AlignedVector<T>(11 * other.size_);
      capacity_ = other.size_;
    }
    for (std::size_t k = 0; k < 11; ++k)
      std::copy_n(other.storage_.begin() + k * other.capacity_, other.size_, storage_.begin() + k * capacity_);
    size_ = other.size_;
  }

  AlignedVector<T> storage_;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
};

/// out[i] = log BMM(q[i]), SIMD in T, TBB-parallel (contract above). Sizes of q's four components
/// and of out must match, and the 11 coefficient arrays must have one length (std::invalid_argument
/// otherwise); any n, any alignment; out must not overlap q. Unchecked (per-sample hot path): q[i]
/// is taken as unit; a NaN or Inf q[i] gives a non-finite out[i] (no exception, no loop).
template <class T>
void mixture_log_density(const MixtureCoefficientsView<T>& coefficients, std::type_identity_t<QuaternionSpan<T>> q,
                         std::type_identity_t<std::span<T>> out);

template <class T>
void mixture_log_density(const MixtureCoefficients<T>& coefficients, std::type_identity_t<QuaternionSpan<T>> q,
                         std::type_identity_t<std::span<T>> out) {
  mixture_log_density<T>(coefficients.view(), q, out);
}

/// Arithmetic of a batch log-density over double particles.
enum class Precision {
  /// float arithmetic on rounded copies of the particles (16 lanes per AVX-512 register, twice
  /// double's): enough where only weight ratios matter, e.g. SMC weighting.
  float32,
  /// double throughout.
  float64,
};

/// Mixed precision: out[i] = log BMM(q[i]) for double particles and a double output, computed by the
/// float kernel on q rounded to float (in stack buffers of kMixtureParticleChunk particles; no heap).
/// Numeric contract: the float contract above with one more eps_f sum|A_i| for the rounding of q
/// (|q^T A q - q~^T A q~| <= eps_f sum_jk |A_jk| for |q| <= 1):
///   |out - ref| <= eps_f * (5 sum_i p_i (sum_jk |A_i,jk| + |o_i|) + 2 |ref| + 3 N + 8).
/// Sizes as for mixture_log_density (std::invalid_argument otherwise); TBB-parallel in the same
/// fixed ranges, bit-identical for any thread count.
void mixture_log_density_mixed(const MixtureCoefficientsView<float>& coefficients, QuaternionSpan<double> q,
                               std::span<double> out);

/// One component for the scalar reference: log alpha (finite or -inf), A and log F as in
/// MixtureCoefficients::add.
struct MixtureReferenceComponent {
  double log_weight = 0;
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  double log_F = 0;
};

/// Scalar double reference: out[i] = log sum_c exp(sum_jk A_c,jk q_j q_k + log_weight_c - log_F_c)
/// with q converted to double, the full (unsymmetrized) 4 x 4 sum, and the two-pass log-sum-exp
/// (max, then std::exp of the differences, std::log); components of log_weight -inf are skipped and
/// an empty mixture gives -inf. No SIMD, no threads. For tests and benchmarks. Inline as above.
template <class T>
void mixture_log_density_reference(std::span<const MixtureReferenceComponent> components, QuaternionSpan<T> q,
                                   std::span<double> out) {
  const std::size_t n = q.w.size();
  if (q.x.size() != n || q.y.size() != n || q.z.size() != n || out.size() != n)
    throw std::invalid_argument("bmm::mixture_log_density_reference: sizes w=" + std::to_string(n) +
                                " x=" + std::to_string(q.x.size()) + " y=" + std::to_string(q.y.size()) +
                                " z=" + std::to_string(q.z.size()) + " out=" + std::to_string(out.size()) +
                                ", expected all equal");
  std::vector<const MixtureReferenceComponent*> kept;
  for (const auto& c : components)
    if (c.log_weight != -std::numeric_limits<double>::infinity()) kept.push_back(&c);
  std::vector<double> e(kept.size());
  for (std::size_t p = 0; p < n; ++p) {
    const double v[4] = {double(q.w[p]), double(q.x[p]), double(q.y[p]), double(q.z[p])};
    double top = -std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < kept.size(); ++c) {
      double s = 0;
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) s += kept[c]->A(i, j) * v[i] * v[j];
      e[c] = s + kept[c]->log_weight - kept[c]->log_F;
      top = std::max(top, e[c]);
    }
    if (kept.empty()) {
      out[p] = top;  // -inf
      continue;
    }
    double sum = 0;
    for (double ec : e) sum += std::exp(ec - top);
    out[p] = top + std::log(sum);
  }
}

}  // namespace bmm
