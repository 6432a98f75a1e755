#pragma once
// Bingham mixture models (paper eq. 5):
//
//   BMM(x) = sum_i alpha_i B(x; K_i, V_i),   alpha_i >= 0, sum_i alpha_i = 1.
//
// A value type holding the weights and the components. Uniform components (K = 0) and great
// circles (some k = 0) are ordinary components.
#include "bmm/models/bingham.hpp"

#include <cstddef>
#include <span>
#include <string>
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
  /// a log-sum-exp, so weights that would underflow as plain doubles keep their ratios.
  static BinghamMixture from_log_weights(std::span<const double> log_weights, std::vector<Bingham> components);

  std::size_t size() const { return components_.size(); }
  bool empty() const { return components_.empty(); }
  std::span<const double> weights() const { return weights_; }
  std::span<const Bingham> components() const { return components_; }
  double weight(std::size_t i) const { return weights_[i]; }
  const Bingham& component(std::size_t i) const { return components_[i]; }

  /// log BMM(x) for one unit quaternion (w, x, y, z), by a stable log-sum-exp over components.
  double log_density(const Eigen::Vector4d& x) const;
  double log_density(const Quaternion& q) const { return log_density(q.wxyz()); }

 private:
  std::vector<double> weights_;
  std::vector<Bingham> components_;
};

}  // namespace bmm
