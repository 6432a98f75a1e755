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

double checked_sum(std::span<const double> weights) {
  double sum = 0;
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (!(std::isfinite(weights[i]) && weights[i] >= 0))
      throw std::invalid_argument("BinghamMixture: weight " + std::to_string(i) + " = " + format_number(weights[i]) +
                                  " must be finite and >= 0");
    sum += weights[i];
  }
  // Finite weights can still overflow the sum; dividing by inf would leave every weight 0.
  if (!std::isfinite(sum)) throw std::invalid_argument("BinghamMixture: the weights' sum overflows (from_log_weights takes weights beyond the double range)");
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
  build_coefficients();
}

BinghamMixture::BinghamMixture(const Bingham& b) : weights_{1.0}, components_{b} { build_coefficients(); }

BinghamMixture BinghamMixture::from_unnormalized(std::vector<double> weights, std::vector<Bingham> components) {
  BinghamMixture m;
  m.assign_unnormalized(weights, components);
  return m;
}

BinghamMixture BinghamMixture::from_log_weights(std::span<const double> log_weights, std::vector<Bingham> components) {
  BinghamMixture m;
  m.assign_log_weights(log_weights, components);
  return m;
}

void BinghamMixture::assign_unnormalized(std::span<const double> weights, std::span<const Bingham> components) {
  check_sizes(weights.size(), components.size());
  const double sum = checked_sum(weights);
  if (!(sum > 0)) throw std::invalid_argument("BinghamMixture: the weights sum to zero");
  weights_.resize(weights.size());
  for (std::size_t i = 0; i < weights.size(); ++i) weights_[i] = weights[i] / sum;
  components_.assign(components.begin(), components.end());
  log_weights_.clear();  // build_coefficients takes log(weight)
  build_coefficients();
}

void BinghamMixture::assign_log_weights(std::span<const double> log_weights, std::span<const Bingham> components) {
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
  const std::size_t n = log_weights.size();
  weights_.resize(n);
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) sum += weights_[i] = std::exp(log_weights[i] - top);
  for (double& w : weights_) w /= sum;
  // log alpha_i = l_i - (top + log sum): exact even where alpha_i underflows as a double.
  const double log_total = top + std::log(sum);
  log_weights_.resize(n);
  for (std::size_t i = 0; i < n; ++i) log_weights_[i] = log_weights[i] - log_total;
  components_.assign(components.begin(), components.end());
  build_coefficients();
}

void BinghamMixture::clear_for_assignment() {
  weights_.clear();
  log_weights_.clear();
  components_.clear();
  coefficients_float_.clear();
  coefficients_double_.clear();
}

void BinghamMixture::append(double unnormalized_weight, const Bingham& component) {
  weights_.push_back(unnormalized_weight);
  components_.push_back(component);
}

void BinghamMixture::finish_assignment() {
  try {
    check_sizes(weights_.size(), components_.size());
    const double sum = checked_sum(weights_);
    if (!(sum > 0)) throw std::invalid_argument("BinghamMixture: the weights sum to zero");
    for (double& w : weights_) w /= sum;
  } catch (...) {
    clear_for_assignment();
    throw;
  }
  build_coefficients();
}

void BinghamMixture::reserve(std::size_t n) {
  weights_.reserve(n);
  log_weights_.reserve(n);
  components_.reserve(n);
  coefficients_float_.reserve(n);
  coefficients_double_.reserve(n);
}

void BinghamMixture::build_coefficients() {
  // log_weights_ is already set by from_log_weights; the other constructors take log(weight).
  if (log_weights_.size() != weights_.size()) {
    log_weights_.resize(weights_.size());
    for (std::size_t i = 0; i < weights_.size(); ++i) log_weights_[i] = std::log(weights_[i]);  // log 0 = -inf
  }
  coefficients_float_.clear();
  coefficients_double_.clear();
  coefficients_float_.reserve(components_.size());
  coefficients_double_.reserve(components_.size());
  for (std::size_t i = 0; i < components_.size(); ++i) {
    const Eigen::Matrix4d A = components_[i].parameter_matrix();
    coefficients_float_.add(A, components_[i].log_normalizer(), log_weights_[i]);
    coefficients_double_.add(A, components_[i].log_normalizer(), log_weights_[i]);
  }
}

double BinghamMixture::log_density(const Eigen::Vector4d& x) const {
  if (components_.empty()) throw std::logic_error("BinghamMixture::log_density: the mixture is empty");
  constexpr double minus_inf = -std::numeric_limits<double>::infinity();
  double top = minus_inf;
  for (std::size_t i = 0; i < size(); ++i)
    if (log_weights_[i] > minus_inf) top = std::max(top, log_weights_[i] + components_[i].log_density(x));
  double sum = 0;
  for (std::size_t i = 0; i < size(); ++i)
    if (log_weights_[i] > minus_inf) sum += std::exp(log_weights_[i] + components_[i].log_density(x) - top);
  return top + std::log(sum);
}

void BinghamMixture::log_density(QuaternionSpan<float> q, std::span<float> out) const {
  if (components_.empty()) throw std::logic_error("BinghamMixture::log_density: the mixture is empty");
  mixture_log_density<float>(coefficients_float_.view(), q, out);
}

void BinghamMixture::log_density(QuaternionSpan<double> q, std::span<double> out) const {
  if (components_.empty()) throw std::logic_error("BinghamMixture::log_density: the mixture is empty");
  mixture_log_density<double>(coefficients_double_.view(), q, out);
}

void BinghamMixture::log_density(QuaternionSpan<double> q, std::span<double> out, Precision precision) const {
  if (components_.empty()) throw std::logic_error("BinghamMixture::log_density: the mixture is empty");
  if (precision == Precision::float32)
    mixture_log_density_mixed(coefficients_float_.view(), q, out);
  else
    mixture_log_density<double>(coefficients_double_.view(), q, out);
}

Eigen::Matrix4d BinghamMixture::scatter() const {
  Eigen::Matrix4d S = Eigen::Matrix4d::Zero();
  for (std::size_t i = 0; i < size(); ++i) S += weights_[i] * components_[i].scatter();
  return S;
}

}  // namespace bmm
