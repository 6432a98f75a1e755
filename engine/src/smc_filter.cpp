#include "bmm/engine/smc_filter.hpp"

#include "bmm/kernels/quaternion_batch.hpp"
#include "bmm/models/motion.hpp"
#include "bmm/models/sampling.hpp"
#include "bmm/models/warm_up.hpp"
#include "filter_support.hpp"

#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <optional>
#include <stdexcept>
#include <utility>

namespace bmm {

using filter_detail::Clock;
using filter_detail::derived_seed;
using filter_detail::since;

std::string SmcOptions::validate() const {
  if (particles < 2) return "SmcOptions: particles = " + std::to_string(particles) + " must be >= 2";
  if (particles > (std::size_t{1} << 31)) return "SmcOptions: particles = " + std::to_string(particles) + " must be <= 2^31";
  if (auto e = filter_detail::check_threads(threads); !e.empty()) return "SmcOptions: " + e;
  if (weighting_precision != Precision::float32 && weighting_precision != Precision::float64)
    return "SmcOptions: weighting_precision must be float32 or float64 (got enum value " +
           std::to_string(static_cast<int>(weighting_precision)) + ")";
  if (auto e = resampling.validate(); !e.empty()) return "SmcOptions.resampling: " + e;
  if (auto e = fit.validate(); !e.empty()) return "SmcOptions.fit: " + e;
  if (auto e = sampling.validate(); !e.empty()) return "SmcOptions.sampling: " + e;
  return {};
}

SmcFilter::SmcFilter(const SmcOptions& options, SmcStages stages) : options_(options) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
  arena_ = filter_detail::choose_arena(options_.arena, options_.threads, owned_arena_);
  warm_up_threads(arena_);  // the arena's threads now, not in the first step
  resampler_ = stages.resampler ? std::move(stages.resampler) : make_particle_resampler(options_.resampling);
  fitter_ = stages.fitter ? std::move(stages.fitter) : make_mixture_fitter(options_.fit);
  sampler_ = stages.sampler ? std::move(stages.sampler) : make_prior_sampler(options_.sampling);
  const std::size_t m = options_.particles;
  particles_.resize(m);
  next_particles_.resize(m);
  log_weights_.resize(m);
  // Every buffer of the step path now (inside the arena, so per-thread scratch has a slot for each
  // of its threads), so steps allocate nothing (tests/test_step_allocations.cpp).
  capacity_ = fitter_->max_components();
  posterior_.reserve(capacity_);
  next_posterior_.reserve(capacity_);
  arena_->execute([&] {
    resampler_->reserve(m);
    fitter_->reserve(m, true);  // its buffers now, not as page faults in the first step
    sampler_->reserve(capacity_);
  });
  summary_.threads_requested = options_.threads;
  summary_.threads_used = arena_->max_concurrency();
  reset();
}

SmcFilter::~SmcFilter() = default;

void SmcFilter::reset() {
  filter_detail::assign_uniform_prior(next_posterior_);
  draw_prior();
}

void SmcFilter::reset(const BinghamMixture& prior) {
  if (prior.empty()) throw std::invalid_argument("SmcFilter::reset: the prior mixture is empty");
  next_posterior_ = prior;  // within the reserved storage for at most prior_capacity() components
  draw_prior();
}

// The prior in next_posterior_ becomes the posterior, with particles drawn from it: everything is
// written to the scratch halves first, then swapped in, so a throwing sampler changes nothing.
void SmcFilter::draw_prior() {
  arena_->execute([&] {
    sampler_->sample(next_posterior_, derived_seed(options_.seed, 0, filter_detail::kPrior),
                     next_particles_.mutable_view());
  });
  std::swap(posterior_, next_posterior_);
  std::swap(particles_, next_particles_);
  steps_ = 0;
  predictions_ = 0;
  summary_ = filter_detail::summary_before_first_step(summary_);
}

// Writes the scratch halves only (next posterior, next particles), then swaps them in.
void SmcFilter::predict(const Quaternion& u, const Bingham& noise) {
  bmm::predict(posterior_, u, noise, next_posterior_);  // validates u (std::invalid_argument)
  const Quaternion t = u.normalized();
  const std::uint64_t seed = filter_detail::prediction_seed(options_.seed, steps_, predictions_);
  // One sampling block per task, composed while it is in cache: block b draws from block number b
  // of the seed, exactly as one sampling call over all particles would.
  std::optional<IsotropicSampler> isotropic_sampler;  // its envelope once per prediction
  if (is_isotropic(noise) && noise.kappa()[0] <= kIsotropicSamplerMaxKappa) isotropic_sampler.emplace(noise);
  SamplingOptions noise_sampling;
  const std::size_t block = noise_sampling.block_size;
  const std::size_t blocks = (options_.particles + block - 1) / block;
  arena_->execute([&] {
    oneapi::tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
      const std::size_t begin = b * block, count = std::min(block, options_.particles - begin);
      const MutableQuaternionSpan<double> next = next_particles_.mutable_view().subspan(begin, count);
      const QuaternionSpan<double> drawn = next_particles_.view().subspan(begin, count);
      SamplingOptions o = noise_sampling;
      o.first_stream = b;
      if (isotropic_sampler) isotropic_sampler->sample(seed, next, o);  // the common process noise
      else sample(noise, seed, next, o);
      compose_normalized<double>(drawn, t, particles_.view().subspan(begin, count), next);  // (n o u) o x
    });
  });
  std::swap(posterior_, next_posterior_);
  std::swap(particles_, next_particles_);
  ++predictions_;
}

void SmcFilter::predict(const Quaternion& u) {
  rotated(posterior_, u, next_posterior_);  // validates u (std::invalid_argument)
  const Quaternion t = u.normalized();
  arena_->execute([&] {
    const MutableQuaternionSpan<double> next = next_particles_.mutable_view();
    multiply<double>(t, particles_.view(), next);
    normalize<double>(next_particles_.view(), next);
  });
  std::swap(posterior_, next_posterior_);
  std::swap(particles_, next_particles_);
}

const StepSummary& SmcFilter::step(const BinghamMixture& measurement) {
  if (measurement.empty()) throw std::invalid_argument("SmcFilter::step: the measurement mixture is empty");
  const std::size_t t = steps_ + 1;
  StepSummary s;
  s.step = t;
  s.threads_requested = options_.threads;
  s.threads_used = arena_->max_concurrency();
  const auto t_step = Clock::now();
  // The stages write only scratch (log-weights, the resampler's own buffers, the next posterior and
  // particles); the filter's state changes after the last stage returned (strong guarantee).
  arena_->execute([&] {
    auto t0 = Clock::now();
    measurement.log_density(particles_.view(), std::span<double>(log_weights_), options_.weighting_precision);
    s.weighting_seconds = since(t0);

    t0 = Clock::now();
    const ResampledSet resampled =
        resampler_->resample(particles_.view(), log_weights_, derived_seed(options_.seed, t, filter_detail::kResampling));
    s.resampling_seconds = since(t0);

    t0 = Clock::now();
    fitter_->fit(resampled.particles, resampled.multiplicity, derived_seed(options_.seed, t, filter_detail::kFit),
                 next_posterior_);
    s.fit_seconds = since(t0);

    t0 = Clock::now();
    sampler_->sample(next_posterior_, derived_seed(options_.seed, t, filter_detail::kSampling),
                     next_particles_.mutable_view());
    s.sampling_seconds = since(t0);
  });
  s.resampling = resampler_->summary();
  s.effective_sample_size = s.resampling.effective_sample_size;
  s.fit = fitter_->summary();
  s.sampling = sampler_->summary();
  s.components = next_posterior_.size();
  std::swap(posterior_, next_posterior_);
  std::swap(particles_, next_particles_);
  steps_ = t;
  predictions_ = 0;
  s.seconds = since(t_step);
  summary_ = s;
  return summary_;
}

}  // namespace bmm
