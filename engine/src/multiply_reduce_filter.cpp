#include "bmm/engine/multiply_reduce_filter.hpp"
#include "bmm/models/warm_up.hpp"

#include "bmm/models/motion.hpp"
#include "filter_support.hpp"

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace bmm {

using filter_detail::Clock;
using filter_detail::since;

std::string MultiplyReduceOptions::validate() const {
  if (n_max < 1) return "MultiplyReduceOptions: n_max must be >= 1";
  if (n_max > kMaxNmax)
    return "MultiplyReduceOptions: n_max = " + std::to_string(n_max) + " must be <= 2^24 (the reduction's n x n tables of "
           "N_max x measurement components would not fit)";
  if (auto e = filter_detail::check_threads(threads); !e.empty()) return "MultiplyReduceOptions: " + e;
  if (auto e = reduction.validate(); !e.empty()) return "MultiplyReduceOptions.reduction: " + e;
  if (measurement_capacity > kMaxProductComponents / n_max)
    return "MultiplyReduceOptions: n_max = " + std::to_string(n_max) + " times measurement_capacity = " +
           std::to_string(measurement_capacity) + " is more than 2^28 product components (expected at most " +
           std::to_string(kMaxProductComponents / n_max) + " measurement components)";
  return {};
}

MultiplyReduceFilter::MultiplyReduceFilter(const MultiplyReduceOptions& options, MultiplyReduceStages stages)
    : options_(options) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
  arena_ = filter_detail::choose_arena(options_.arena, options_.threads, owned_arena_);
  warm_up_threads(arena_);  // the arena's threads now, not in the first step
  reducer_ = stages.reducer ? std::move(stages.reducer) : std::shared_ptr<MixtureReducer>(make_reducer(options_.reduction));
  MixtureProductOptions po;
  po.weights = options_.exact_product_weights ? MixtureProductWeights::exact : MixtureProductWeights::dropped_integral;
  multiplier_ = MixtureMultiplier(po);
  posterior_.reserve(options_.n_max);
  next_posterior_.reserve(options_.n_max);
  summary_.threads_requested = options_.threads;
  summary_.threads_used = arena_->max_concurrency();
  reset();
  if (options_.measurement_capacity > 0) reserve(options_.measurement_capacity);
}

void MultiplyReduceFilter::reserve(std::size_t measurement_components) {
  arena_->execute([&] { reserve_product(options_.n_max, std::max<std::size_t>(measurement_components, 1)); });
}

void MultiplyReduceFilter::reserve_product(std::size_t prior_components, std::size_t measurement_components) {
  if (measurement_components > MultiplyReduceOptions::kMaxProductComponents / prior_components)
    throw std::invalid_argument("MultiplyReduceOptions: " + std::to_string(prior_components) + " prior times " +
                                std::to_string(measurement_components) +
                                " measurement components is more than 2^28 product components (the "
                                "reduction's n x n tables would not fit size_t)");
  const std::size_t largest = prior_components * measurement_components;
  if (largest <= reserved_product_) return;
  multiplier_.reserve(largest);
  product_.reserve(largest);
  reducer_->reserve(largest);
  reserved_product_ = largest;
}

MultiplyReduceFilter::~MultiplyReduceFilter() = default;

void MultiplyReduceFilter::reset() {
  filter_detail::assign_uniform_prior(posterior_);
  steps_ = 0;
  summary_ = filter_detail::summary_before_first_step(summary_);
}

void MultiplyReduceFilter::reset(const BinghamMixture& prior) {
  if (prior.empty()) throw std::invalid_argument("MultiplyReduceFilter::reset: the prior mixture is empty");
  next_posterior_ = prior;  // within the reserved storage for at most n_max components
  std::swap(posterior_, next_posterior_);
  steps_ = 0;
  summary_ = filter_detail::summary_before_first_step(summary_);
}

void MultiplyReduceFilter::predict(const Quaternion& u, const Bingham& noise) {
  bmm::predict(posterior_, u, noise, next_posterior_);  // scratch; validates u
  std::swap(posterior_, next_posterior_);
}

void MultiplyReduceFilter::predict(const Quaternion& u) {
  rotated(posterior_, u, next_posterior_);  // scratch; validates u
  std::swap(posterior_, next_posterior_);
}

const StepSummary& MultiplyReduceFilter::step(const BinghamMixture& measurement) {
  if (measurement.empty()) throw std::invalid_argument("MultiplyReduceFilter::step: the measurement mixture is empty");
  StepSummary s;
  s.step = steps_ + 1;
  s.threads_requested = options_.threads;
  s.threads_used = arena_->max_concurrency();
  const auto t_step = Clock::now();
  // The product and the reduction write only scratch (product_, next_posterior_); the posterior is
  // swapped in after the reducer returned (strong guarantee).
  arena_->execute([&] {
    auto t0 = Clock::now();
    // Storage for the largest product a measurement of this size can give (n_max x M), reserved
    // when a measurement is larger than any before (or than measurement_capacity).
    reserve_product(std::max(options_.n_max, posterior_.size()), measurement.size());
    multiplier_.multiply(posterior_, measurement, product_);
    s.product_seconds = since(t0);
    s.components_before_reduction = product_.size();
    t0 = Clock::now();
    reducer_->reduce(product_, options_.n_max, next_posterior_);
    s.reduction_seconds = since(t0);
  });
  s.reduction = reducer_->summary();
  s.components = next_posterior_.size();
  std::swap(posterior_, next_posterior_);
  ++steps_;
  s.seconds = since(t_step);
  summary_ = s;
  return summary_;
}

}  // namespace bmm
