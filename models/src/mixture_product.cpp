#include "bmm/models/mixture_product.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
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

BinghamMixture multiply(const BinghamMixture& a, const BinghamMixture& b, const MixtureProductOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  check_not_empty("multiply", a, b);
  const std::size_t N = a.size(), M = b.size();
  // One product (an eigendecomposition and a normalizer) per pair, each independent of the others.
  std::vector<std::optional<BinghamProduct>> products(N * M);
  tbb::parallel_for(std::size_t{0}, N * M, [&](std::size_t k) {
    products[k].emplace(multiply(a.component(k / M), b.component(k % M)));
  });
  std::vector<double> log_weights(N * M);
  std::vector<Bingham> components;
  components.reserve(N * M);
  for (std::size_t k = 0; k < N * M; ++k) {
    // log alpha_i + log beta_j (+ log I_ij): -inf for a zero weight, which from_log_weights keeps as 0.
    log_weights[k] = a.log_weights()[k / M] + b.log_weights()[k % M];
    if (options.weights == MixtureProductWeights::exact) log_weights[k] += products[k]->log_integral;
    components.push_back(std::move(products[k]->product));
  }
  return BinghamMixture::from_log_weights(log_weights, std::move(components));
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
