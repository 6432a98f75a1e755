#pragma once
// The sequential Monte Carlo filter (paper II.C.2): M equally weighted particles. A step
//   1. weights them by the measurement mixture (SIMD log-density, TBB-parallel),
//   2. resamples them (ParticleResampler; built-in: systematic), giving the distinct ancestors with
//      their copy counts,
//   3. fits a mixture to that weighted set (MixtureFitter; built-in: sample consensus) — the fit is
//      the posterior —, and
//   4. draws the next prior's particles from it (PriorSampler; built-in: the exact sampler).
// Stages 2-4 are injectable (SmcStages); the rest of orientation_filter.hpp's contract holds for
// any stages that keep theirs.
#include "bmm/engine/mixture_fit.hpp"
#include "bmm/engine/orientation_filter.hpp"
#include "bmm/engine/particle_resampler.hpp"
#include "bmm/engine/prior_sampler.hpp"
#include "bmm/engine/resampling.hpp"
#include "bmm/kernels/soa.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_sampling.hpp"

#include <oneapi/tbb/task_arena.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace bmm {

struct SmcOptions {
  /// Particles M (paper: 100,000).
  std::size_t particles = 100000;
  /// Base seed; step t's stages draw from streams derived from (seed, t, stage).
  std::uint64_t seed = 0;
  /// Threads of the filter's task_arena; 0 = all cores; more than the cores: the cores (arena_threads).
  int threads = 0;
  /// If set, the filter runs its parallel stages in this arena (e.g. the host application's own,
  /// to share its thread budget) instead of creating one; `threads` is then ignored. Not owned: it
  /// must outlive the filter. All oneTBB arenas draw on one process-wide worker pool sized to the
  /// hardware, so the filter's work never adds threads beyond it either way.
  oneapi::tbb::task_arena* arena = nullptr;
  /// Arithmetic of the weighting stage (the particles are double either way): float32 runs the
  /// measurement log-density in float; log-weights then carry an absolute error of
  /// ~1e-7 (sum |A| + |log F|) (a few 1e-4 nats at kappa ~ -900), far below the Monte-Carlo noise of
  /// the weights. Its MAP-error cost is measured in bench/README.md ("bench_filters", float32 weighting).
  Precision weighting_precision = Precision::float32;
  /// The built-in resampling stage (used unless SmcStages::resampler is given).
  ResamplingOptions resampling{};
  /// The built-in fitter (used unless SmcStages::fitter is given).
  MixtureFitOptions fit{};
  /// The built-in prior sampler (used unless SmcStages::sampler is given): how the next prior's
  /// particles are drawn from the fitted posterior (paper: Metropolis-Hastings; the exact sampler is
  /// the default here, cheaper per effective sample).
  MixtureSamplingOptions sampling{};

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// Stages a user supplies instead of the built-in ones (null: built from the options). The filter
/// shares ownership; a stage object must serve one filter at a time (the filter calls it from its
/// arena, without locking).
struct SmcStages {
  std::shared_ptr<ParticleResampler> resampler;
  std::shared_ptr<MixtureFitter> fitter;
  std::shared_ptr<PriorSampler> sampler;
};

class SmcFilter final : public OrientationFilter {
 public:
  /// Validates the options (std::invalid_argument), builds the missing stages, reserves every
  /// buffer (the stages' through their reserve()) and draws the uniform first prior.
  explicit SmcFilter(const SmcOptions& options = {}, SmcStages stages = {});
  ~SmcFilter() override;

  const StepSummary& step(const BinghamMixture& measurement) override;
  /// Each particle x becomes n o u o x with its own noise sample n (exact sampler, seeded by the
  /// filter's seed, the step count and the predictions since the last step); the posterior mixture
  /// becomes predict(posterior(), u, noise) (models/motion.hpp: rotated exactly, the noise by the
  /// second moment).
  void predict(const Quaternion& u, const Bingham& noise) override;
  /// Each particle x becomes u o x; the posterior mixture rotated(posterior(), u).
  void predict(const Quaternion& u) override;
  void reset() override;
  /// The particles are drawn from `prior` by the prior sampler (the seed of a new filter's first
  /// prior), so reset(BinghamMixture(Bingham::uniform())) is reset().
  void reset(const BinghamMixture& prior) override;
  /// The fitter's max_components(): the posterior's storage.
  std::size_t prior_capacity() const override { return capacity_; }
  const BinghamMixture& posterior() const override { return posterior_; }
  std::size_t steps() const override { return steps_; }
  const StepSummary& last_summary() const override { return summary_; }
  const char* name() const override { return "smc"; }

  /// The current prior particles (after a step: drawn from the posterior).
  QuaternionSpan<double> particles() const { return particles_.view(); }
  const SmcOptions& options() const { return options_; }
  const ParticleResampler& resampler() const { return *resampler_; }
  const MixtureFitter& fitter() const { return *fitter_; }
  const PriorSampler& sampler() const { return *sampler_; }

 private:
  void draw_prior();

  SmcOptions options_;
  std::unique_ptr<oneapi::tbb::task_arena> owned_arena_;
  oneapi::tbb::task_arena* arena_ = nullptr;  // owned_arena_ or options_.arena
  std::shared_ptr<ParticleResampler> resampler_;
  std::shared_ptr<MixtureFitter> fitter_;
  std::shared_ptr<PriorSampler> sampler_;
  std::size_t capacity_ = 0;              // components posterior_ and next_posterior_ have room for
  QuaternionArray<double> particles_;     // prior particles
  QuaternionArray<double> next_particles_;  // the step's new prior, swapped in when the step succeeds
  std::vector<double> log_weights_;
  BinghamMixture posterior_;
  BinghamMixture next_posterior_;         // the step's fit, swapped in when the step succeeds
  std::size_t steps_ = 0;
  std::size_t predictions_ = 0;           // since the last step or reset: the prediction seeds
  StepSummary summary_;
};

}  // namespace bmm
