#include "bmm/models/mixture.hpp"

#include "format_number.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace bmm {
namespace {

using detail::format_number;

void check_sizes(std::size_t weights, std::size_t components) {
  if (weights != components)
    throw std::invalid_argument("BinghamMixture: " + std::to_string(weights) + " weights for " +
                                std::to_string(components) + " components");
  if (components == 0) throw std::invalid_argument("BinghamMixture: no components");
}

double checked_sum(const std::vector<double>& weights) {
  double sum = 0;
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (!(std::isfinite(weights[i]) && weights[i] >= 0))
      throw std::invalid_argument("BinghamMixture: weight " + std::to_string(i) + " = " + format_number(weights[i]) +
                                  " must be finite and >= 0");
    sum += weights[i];
  }
  return sum;
}

}  // namespace

BinghamMixture::BinghamMixture(std::vector<double> weights, std::vector<Bingham> components) {
  check_sizes(weights.size(), components.size());
  const double sum = checked_sum(weights);
  if (!(std::abs(sum - 1) <= kWeightSumTolerance))
    throw std::invalid_argument("BinghamMixture: weights sum to " + format_number(sum) + "; expected 1 (within " +
                                format_number(kWeightSumTolerance, 3) + ")");
  for (double& w : weights) w /= sum;
  weights_ = std::move(weights);
  components_ = std::move(components);
}

BinghamMixture::BinghamMixture(const Bingham& b) : weights_{1.0}, components_{b} {}

BinghamMixture BinghamMixture::from_unnormalized(std::vector<double> weights, std::vector<Bingham> components) {
  check_sizes(weights.size(), components.size());
  const double sum = checked_sum(weights);
  if (!(sum > 0)) throw std::invalid_argument("BinghamMixture: the weights sum to zero");
  for (double& w : weights) w /= sum;
  BinghamMixture m;
  m.weights_ = std::move(weights);
  m.components_ = std::move(components);
  return m;
}

BinghamMixture BinghamMixture::from_log_weights(std::span<const double> log_weights, std::vector<Bingham> components) {
  check_sizes(log_weights.size(), components.size());
  double top = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < log_weights.size(); ++i) {
    const double l = log_weights[i];
    if (std::isnan(l) || l == std::numeric_limits<double>::infinity())
      throw std::invalid_argument("BinghamMixture: log-weight " + std::to_string(i) + " = " + format_number(l) +
                                  " must be finite or -inf");
    top = std::max(top, l);
  }
  if (!std::isfinite(top)) throw std::invalid_argument("BinghamMixture: every log-weight is -inf");
  std::vector<double> weights(log_weights.size());
  double sum = 0;
  for (std::size_t i = 0; i < weights.size(); ++i) sum += weights[i] = std::exp(log_weights[i] - top);
  for (double& w : weights) w /= sum;
  BinghamMixture m;
  m.weights_ = std::move(weights);
  m.components_ = std::move(components);
  return m;
}

double BinghamMixture::log_density(const Eigen::Vector4d& x) const {
  if (components_.empty()) throw std::logic_error("BinghamMixture::log_density: the mixture is empty");
  double top = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < size(); ++i)
    if (weights_[i] > 0) top = std::max(top, std::log(weights_[i]) + components_[i].log_density(x));
  double sum = 0;
  for (std::size_t i = 0; i < size(); ++i)
    if (weights_[i] > 0) sum += std::exp(std::log(weights_[i]) + components_[i].log_density(x) - top);
  return top + std::log(sum);
}

}  // namespace bmm
