#pragma once
// Product of two Bingham mixtures (paper eq. 13), the Bayes update of the multiply & reduce filter:
//
//   P(q) = A(q) B(q) / Z,   A = sum_i alpha_i A_i,  B = sum_j beta_j B_j,
//   A(q) B(q) = sum_ij alpha_i beta_j A_i(q) B_j(q) = sum_ij alpha_i beta_j I_ij C_ij(q),
//
// with C_ij the normalized product Bingham of A_i and B_j and I_ij = Int_{S^3} A_i B_j dS
// (bmm::multiply, bingham.hpp: exact, log I_ij = max c + log F(K) - log F_i - log F_j). So P is the
// N x M mixture with weights
//
//   w_ij = alpha_i beta_j I_ij / Z,   Z = sum_ij alpha_i beta_j I_ij = Int A B dS,
//
// combined in log space (log alpha_i + log beta_j + log I_ij) and normalized by
// BinghamMixture::from_log_weights, so products of peaked, distant components (I_ij ~ e^-1000)
// keep their ratios. Component (i, j) is stored at index i * M + j; pairs with a zero weight keep
// their place with weight 0.
//
// MixtureProductWeights::dropped_integral uses w_ij ∝ alpha_i beta_j instead, as the C library
// the paper used does. That is not the product of the two densities (a pair whose
// components barely overlap gets the same weight as one whose components coincide); with the
// 4-fold symmetric measurement model it drives M+R to flipped hypotheses (up to 180 degrees off,
// the paper's reported M+R failure with p_S). It exists only to reproduce that comparison.
#include "bmm/models/mixture.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace bmm {

enum class MixtureProductWeights {
  /// w_ij ∝ alpha_i beta_j Int(A_i B_j): the exact product (eq. 13). Use this.
  exact,
  /// w_ij ∝ alpha_i beta_j: the paper's C library's weights, for comparison only (see above).
  dropped_integral,
};

struct MixtureProductOptions {
  MixtureProductWeights weights = MixtureProductWeights::exact;

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// The normalized product mixture above (N * M components, TBB-parallel over the pairs; the result
/// does not depend on the thread count). Throws std::invalid_argument on invalid options,
/// std::logic_error if either mixture is empty, and std::invalid_argument (from
/// BinghamMixture::from_log_weights) if every pair has weight zero.
BinghamMixture multiply(const BinghamMixture& a, const BinghamMixture& b, const MixtureProductOptions& options = {});

/// The same product with reusable storage, for loops that must not allocate (the M+R step): the
/// multiplier owns the per-pair buffers, `out` keeps its own, so once both have held N * M
/// components a product of that size performs no heap allocation. Same result as multiply() above.
class MixtureMultiplier {
 public:
  /// Validates `options` (std::invalid_argument).
  explicit MixtureMultiplier(const MixtureProductOptions& options = {});
  /// out = the normalized product of a and b. `out` must not be `a` or `b` (std::invalid_argument);
  /// otherwise as multiply().
  void multiply(const BinghamMixture& a, const BinghamMixture& b, BinghamMixture& out);
  /// Buffers for products of up to `pairs` components.
  void reserve(std::size_t pairs);
  const MixtureProductOptions& options() const { return options_; }

 private:
  MixtureProductOptions options_;
  std::vector<double> log_weights_;
  std::vector<Bingham> components_;
};

/// log Z = log Int A B dS = log sum_ij alpha_i beta_j I_ij (the evidence of the Bayes update, e.g.
/// for tests or model comparison). Throws std::logic_error if either mixture is empty.
double log_product_integral(const BinghamMixture& a, const BinghamMixture& b);

}  // namespace bmm
