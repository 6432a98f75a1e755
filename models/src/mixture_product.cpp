#include "bmm/models/mixture_product.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace bmm {

std::string MixtureProductOptions::validate() const {
  if (weights != MixtureProductWeights::exact && weights != MixtureProductWeights::dropped_integral)
    return "MixtureProductOptions.weights must be exact or dropped_integral (got enum value " +
           std::to_string(static_cast<int>(weights)) + ")";
  return {};
}

namespace {

void check_not_empty(const char* function, const BinghamMixture& a, const BinghamMixture& b) {
  if (a.empty() || b.empty())
    throw std::logic_error(std::string(function) + ": the " + (a.empty() ? "first" : "second") + " mixture is empty");
}

}  // namespace

MixtureMultiplier::MixtureMultiplier(const MixtureProductOptions& options) : options_(options) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
}

void MixtureMultiplier::reserve(std::size_t pairs) {
  log_weights_.reserve(pairs);
  components_.reserve(pairs);
}

void MixtureMultiplier::multiply(const BinghamMixture& a, const BinghamMixture& b, BinghamMixture& out) {
  check_not_empty("multiply", a, b);
  if (&out == &a || &out == &b)
    throw std::invalid_argument("MixtureMultiplier::multiply: the output mixture is also an input; expected a distinct one");
  const std::size_t N = a.size(), M = b.size();
  log_weights_.resize(N * M);
  components_.resize(N * M);
  const bool exact = options_.weights == MixtureProductWeights::exact;
  // One product (an eigendecomposition and a normalizer) per pair, each independent of the others.
  tbb::parallel_for(std::size_t{0}, N * M, [&](std::size_t k) {
    const std::size_t i = k / M, j = k % M;
    BinghamProduct p = bmm::multiply(a.component(i), b.component(j));
    components_[k] = p.product;
    // log alpha_i + log beta_j (+ log I_ij): -inf for a zero weight, which assign_log_weights keeps as 0.
    log_weights_[k] = a.log_weights()[i] + b.log_weights()[j] + (exact ? p.log_integral : 0.0);
  });
  out.assign_log_weights(log_weights_, components_);
}

BinghamMixture multiply(const BinghamMixture& a, const BinghamMixture& b, const MixtureProductOptions& options) {
  MixtureMultiplier multiplier(options);
  BinghamMixture out;
  multiplier.multiply(a, b, out);
  return out;
}

double log_product_integral(const BinghamMixture& a, const BinghamMixture& b) {
  check_not_empty("log_product_integral", a, b);
  constexpr double minus_inf = -std::numeric_limits<double>::infinity();
  std::vector<double> terms;
  terms.reserve(a.size() * b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) {
      const double lw = a.log_weights()[i] + b.log_weights()[j];
      terms.push_back(lw == minus_inf ? minus_inf : lw + multiply(a.component(i), b.component(j)).log_integral);
    }
  const double top = *std::max_element(terms.begin(), terms.end());
  if (top == minus_inf) return minus_inf;
  double sum = 0;
  for (double t : terms) sum += std::exp(t - top);
  return top + std::log(sum);
}

}  // namespace bmm
