#include "bmm/engine/filters.hpp"

#include "bmm/models/mixture_product.hpp"
#include "bmm/models/sampling.hpp"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace bmm {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Independent 64-bit seeds for (base seed, step, stage): splitmix64 of a distinct input each.
std::uint64_t derived_seed(std::uint64_t seed, std::size_t step, int stage) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (4 * static_cast<std::uint64_t>(step) + static_cast<std::uint64_t>(stage) + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

enum Stage { kPrior = 0, kResampling = 1, kFit = 2, kSampling = 3 };

/// The host's arena if given, else a new one of `threads` threads owned by `owned`.
oneapi::tbb::task_arena* choose_arena(oneapi::tbb::task_arena* host, int threads,
                                      std::unique_ptr<oneapi::tbb::task_arena>& owned) {
  if (host) return host;
  // (Copied to a prvalue first: TBB declares `automatic` without an out-of-line definition.)
  const int automatic = int{oneapi::tbb::task_arena::automatic};
  owned = std::make_unique<oneapi::tbb::task_arena>(threads == 0 ? automatic : threads);
  return owned.get();
}

std::string check_threads(int threads) {
  if (threads < 0) return "threads = " + std::to_string(threads) + " must be >= 0 (0 = all cores)";
  return {};
}

}  // namespace

std::string SmcOptions::validate() const {
  if (particles < 2) return "SmcOptions: particles = " + std::to_string(particles) + " must be >= 2";
  if (particles > (std::size_t{1} << 31)) return "SmcOptions: particles = " + std::to_string(particles) + " must be <= 2^31";
  if (auto e = check_threads(threads); !e.empty()) return "SmcOptions: " + e;
  if (weighting_precision != Precision::float32 && weighting_precision != Precision::float64)
    return "SmcOptions: weighting_precision must be float32 or float64 (got enum value " +
           std::to_string(static_cast<int>(weighting_precision)) + ")";
  if (auto e = resampling.validate(); !e.empty()) return "SmcOptions.resampling: " + e;
  if (auto e = fit.validate(); !e.empty()) return "SmcOptions.fit: " + e;
  if (auto e = sampling.validate(); !e.empty()) return "SmcOptions.sampling: " + e;
  return {};
}

SmcFilter::SmcFilter(const SmcOptions& options) : options_(options), resampler_(options.resampling) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
  arena_ = choose_arena(options_.arena, options_.threads, owned_arena_);
  fitter_ = make_mixture_fitter(options_.fit);
  const std::size_t m = options_.particles;
  particles_.resize(m);
  resampled_.resize(m);
  log_weights_.resize(m);
  ancestors_.resize(m);
  resampler_.reserve(m, m);
  posterior_ = BinghamMixture(Bingham::uniform());
  // Every buffer of the step path now (inside the arena, so per-thread scratch has a slot for each
  // of its threads), so steps allocate nothing (tests/test_step_allocations.cpp).
  const std::size_t max_components = max_fitted_components(options_.fit);
  posterior_.reserve(max_components);
  counts_.reserve(max_components);
  counts_.resize(1);
  arena_->execute([&] {
    fitter_->reserve(m);  // its buffers now, not as page faults in the first step
    bmm::sample(posterior_, derived_seed(options_.seed, 0, kPrior), particles_.mutable_view(), counts_, options_.sampling);
  });
  summary_.threads_requested = options_.threads;
  summary_.threads_used = arena_->max_concurrency();
}

SmcFilter::~SmcFilter() = default;

const StepSummary& SmcFilter::step(const BinghamMixture& measurement) {
  if (measurement.empty()) throw std::invalid_argument("SmcFilter::step: the measurement mixture is empty");
  const std::size_t t = ++steps_;
  StepSummary s;
  s.step = t;
  s.threads_requested = options_.threads;
  s.threads_used = arena_->max_concurrency();
  const auto t_step = Clock::now();
  arena_->execute([&] {
    auto t0 = Clock::now();
    measurement.log_density(particles_.view(), std::span<double>(log_weights_), options_.weighting_precision);
    s.weighting_seconds = since(t0);

    t0 = Clock::now();
    const ResamplingSummary r = resampler_.resample(log_weights_, derived_seed(options_.seed, t, kResampling), 0, ancestors_);
    s.effective_sample_size = r.effective_sample_size;
    oneapi::tbb::parallel_for(oneapi::tbb::blocked_range<std::size_t>(0, ancestors_.size(), 4096),
                              [&](const oneapi::tbb::blocked_range<std::size_t>& r) {
                                for (std::size_t j = r.begin(); j != r.end(); ++j) resampled_.set(j, particles_[ancestors_[j]]);
                              });
    s.resampling_seconds = since(t0);

    t0 = Clock::now();
    fitter_->fit(resampled_.view(), {}, derived_seed(options_.seed, t, kFit), posterior_);
    s.fit_seconds = since(t0);

    t0 = Clock::now();
    counts_.resize(posterior_.size());
    bmm::sample(posterior_, derived_seed(options_.seed, t, kSampling), particles_.mutable_view(), counts_, options_.sampling);
    s.sampling_seconds = since(t0);
  });
  s.components = posterior_.size();
  s.seconds = since(t_step);
  summary_ = s;
  return summary_;
}

std::string MultiplyReduceOptions::validate() const {
  if (n_max < 1) return "MultiplyReduceOptions: n_max must be >= 1";
  if (auto e = check_threads(threads); !e.empty()) return "MultiplyReduceOptions: " + e;
  if (auto e = reduction.validate(); !e.empty()) return "MultiplyReduceOptions.reduction: " + e;
  return {};
}

MultiplyReduceFilter::MultiplyReduceFilter(const MultiplyReduceOptions& options) : options_(options) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
  arena_ = choose_arena(options_.arena, options_.threads, owned_arena_);
  reducer_ = make_reducer(options_.reduction);
  MixtureProductOptions po;
  po.weights = options_.exact_product_weights ? MixtureProductWeights::exact : MixtureProductWeights::dropped_integral;
  multiplier_ = MixtureMultiplier(po);
  posterior_ = BinghamMixture(Bingham::uniform());
  posterior_.reserve(options_.n_max);
  summary_.threads_requested = options_.threads;
  summary_.threads_used = arena_->max_concurrency();
}

MultiplyReduceFilter::~MultiplyReduceFilter() = default;

const StepSummary& MultiplyReduceFilter::step(const BinghamMixture& measurement) {
  if (measurement.empty()) throw std::invalid_argument("MultiplyReduceFilter::step: the measurement mixture is empty");
  StepSummary s;
  s.step = ++steps_;
  s.threads_requested = options_.threads;
  s.threads_used = arena_->max_concurrency();
  const auto t_step = Clock::now();
  arena_->execute([&] {
    auto t0 = Clock::now();
    // Storage for the largest product a measurement of this size can give (n_max x M), reserved
    // when a measurement is larger than any before: the first step pays, later ones never allocate.
    const std::size_t largest = std::max(options_.n_max, posterior_.size()) * measurement.size();
    if (largest > reserved_product_) {
      multiplier_.reserve(largest);
      product_.reserve(largest);
      reducer_->reserve(largest);
      reserved_product_ = largest;
    }
    multiplier_.multiply(posterior_, measurement, product_);
    s.product_seconds = since(t0);
    s.components_before_reduction = product_.size();
    t0 = Clock::now();
    reducer_->reduce(product_, options_.n_max, posterior_);
    s.reduction_seconds = since(t0);
  });
  s.components = posterior_.size();
  s.seconds = since(t_step);
  summary_ = s;
  return summary_;
}

}  // namespace bmm
