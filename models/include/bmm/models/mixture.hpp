#pragma once
// Bingham mixture models (paper eq. 5):
//
//   BMM(x) = sum_i alpha_i B(x; K_i, V_i),   alpha_i >= 0, sum_i alpha_i = 1.
//
// A value type holding the weights and the components. Uniform components (K = 0) and great
// circles (some k = 0) are ordinary components.
//
// At construction the mixture also builds, once, the structure-of-arrays coefficients of
// bmm/kernels/mixture_kernel.hpp in float and in double (10 monomial coefficients of q^T A_i q and
// the offset log alpha_i - log F_i per component of nonzero weight), so the batch log_density is one
// call of the SIMD log-sum-exp kernel with nothing to set up.
#include "bmm/kernels/mixture_kernel.hpp"
#include "bmm/models/bingham.hpp"

#include <cstddef>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

namespace bmm {

class BinghamMixture {
 public:
  /// Tolerance on |sum_i alpha_i - 1| accepted by the validating constructor.
  static constexpr double kWeightSumTolerance = 1e-9;

  /// The empty mixture (no components; not a density until components are added).
  BinghamMixture() = default;
  /// Validates: equal sizes, at least one component, weights finite and >= 0 summing to 1 within
  /// kWeightSumTolerance (then renormalized to sum exactly 1). Throws std::invalid_argument naming
  /// the offending weight or the sum otherwise.
  BinghamMixture(std::vector<double> weights, std::vector<Bingham> components);
  /// One component of weight 1.
  explicit BinghamMixture(const Bingham& b);

  /// From weights of any positive sum (e.g. products of weights and integrals, eq. 13): each must be
  /// finite and >= 0, the sum > 0; they are divided by their sum.
  static BinghamMixture from_unnormalized(std::vector<double> weights, std::vector<Bingham> components);
  /// From log-weights (any finite values or -inf for zero weight; at least one finite): normalized by
  /// a log-sum-exp, so weights that would underflow as plain doubles keep their ratios. The
  /// normalized log-weights are kept exactly (log_weights()), even where weight() underflows to 0.
  static BinghamMixture from_log_weights(std::span<const double> log_weights, std::vector<Bingham> components);

  /// In-place forms of from_unnormalized and from_log_weights: the same validation and the same
  /// result, written into *this. Its storage is reused, so once it has held (or reserved) as many
  /// components, no heap allocation happens: the filters' step path relies on that. On an exception
  /// *this is unchanged. The spans must not alias this mixture's own weights or components.
  void assign_unnormalized(std::span<const double> weights, std::span<const Bingham> components);
  void assign_log_weights(std::span<const double> log_weights, std::span<const Bingham> components);
  /// Storage for n components, so later assignments of up to n do not allocate.
  void reserve(std::size_t n);

  /// Component-by-component in-place assignment, for producers that make their components one at a
  /// time and must not allocate (the measurement models' in-place forms): clear_for_assignment(),
  /// then append(weight, component) for each, then finish_assignment(), which validates and
  /// normalizes the weights as assign_unnormalized does. Between the calls the mixture is not a
  /// density (do not evaluate it); if finish_assignment() throws, the mixture is left empty.
  void clear_for_assignment();
  void append(double unnormalized_weight, const Bingham& component);
  void finish_assignment();

  std::size_t size() const { return components_.size(); }
  bool empty() const { return components_.empty(); }
  std::span<const double> weights() const { return weights_; }
  std::span<const Bingham> components() const { return components_; }
  double weight(std::size_t i) const { return weights_[i]; }
  const Bingham& component(std::size_t i) const { return components_[i]; }
  /// log alpha_i (-inf for a zero weight). From from_log_weights: the normalized log-weights
  /// themselves (finite where the weight underflows); otherwise log(weight(i)).
  std::span<const double> log_weights() const { return log_weights_; }

  /// log BMM(x) for one unit quaternion (w, x, y, z), by a stable log-sum-exp over the components of
  /// nonzero log_weights() (scalar double; the reference for the batch forms). Unchecked (hot path):
  /// x is taken as unit; a NaN x gives NaN. The batch forms below are unchecked likewise.
  double log_density(const Eigen::Vector4d& x) const;
  double log_density(const Quaternion& q) const { return log_density(q.wxyz()); }

  /// out[i] = log BMM(q[i]) for many unit quaternions (SoA), by the SIMD kernel of
  /// bmm/kernels/mixture_kernel.hpp on the cached coefficients, TBB-parallel, bit-identical for any
  /// thread count. Numeric contract: the kernel's, |err| <= eps_T (4 sum_i p_i (sum|A_i| + |o_i|) +
  /// 2 |log BMM| + 3 N + 8) with p_i the responsibilities at q. Sizes must match
  /// (std::invalid_argument); an empty mixture throws std::logic_error as the scalar form does.
  void log_density(QuaternionSpan<float> q, std::span<float> out) const;
  void log_density(QuaternionSpan<double> q, std::span<double> out) const;
  /// Double particles with the arithmetic chosen: Precision::float64 is the form above,
  /// Precision::float32 the mixed kernel (mixture_log_density_mixed: float arithmetic, twice the lanes,
  /// error bound in eps_f instead of eps_d).
  void log_density(QuaternionSpan<double> q, std::span<double> out, Precision precision) const;

  /// The cached kernel coefficients (components of zero weight left out), for callers that run
  /// mixture_log_density themselves, e.g. on a sub-range.
  template <class T>
  const MixtureCoefficients<T>& log_density_coefficients() const {
    if constexpr (std::is_same_v<T, float>)
      return coefficients_float_;
    else
      return coefficients_double_;
  }

  /// Mixture scatter matrix E[x x^T] = sum_i alpha_i S_i (S_i = component(i).scatter()).
  Eigen::Matrix4d scatter() const;

 private:
  void build_coefficients();

  std::vector<double> weights_;
  std::vector<double> log_weights_;
  std::vector<Bingham> components_;
  MixtureCoefficients<float> coefficients_float_;
  MixtureCoefficients<double> coefficients_double_;
};

}  // namespace bmm
