#pragma once
// The two sequential fusion filters of the paper (II.C), behind one interface.
//
// Static object, no dynamic model (eq. 6): p(q | z_0..z_t) ∝ p(z_t | q) p(q | z_0..z_{t-1}), with the
// measurement likelihood p(z_t | q) given as a Bingham mixture over q (models/measurement_models.hpp
// turns a measurement into one, eqs. 8-11). The first prior is uniform.
//
//   SmcFilter (II.C.2): M equally weighted particles. A step weights them by the measurement mixture
//     (SIMD log-density, TBB-parallel), resamples (systematic by default), fits a mixture to the
//     resampled particles (sample consensus by default) — that fit is the posterior —, and samples the
//     next prior's particles from it. The resampled set is handed to the fit as its distinct
//     ancestors weighted by their copy counts (the same sample set: a copy count is a multiplicity),
//     so that copies of one particle are one sample to the fit (a component needs several distinct
//     ones: SampleConsensusOptions::min_inliers) and no M-particle gather is needed.
//   MultiplyReduceFilter (II.C.1): posterior = the exact product of the prior and measurement
//     mixtures (eq. 13, weights carrying each pair's integral), reduced to N_max components (Runnalls
//     by default, eq. 14).
//
// Stages are chosen by value in the options; every stage sees only its own options. Each filter runs
// its parallel stages inside its own oneTBB task_arena with `threads` threads (0: all cores) — or in an
// arena the host application passes in (`arena`) —, so a host
// application's own TBB work is not oversubscribed and one thread works. Same seed, same result, on any
// thread count.
#include "bmm/engine/mixture_fit.hpp"
#include "bmm/engine/reduction.hpp"
#include "bmm/engine/resampling.hpp"
#include "bmm/kernels/soa.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_product.hpp"
#include "bmm/models/mixture_sampling.hpp"

#include <oneapi/tbb/task_arena.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace bmm {

/// What one step did. Times are wall-clock seconds; stages a filter does not have stay 0.
struct StepSummary {
  std::size_t step = 0;             ///< 1 for the first measurement
  double seconds = 0;               ///< the whole step
  double weighting_seconds = 0;     ///< SMC: measurement log-density of every particle
  double resampling_seconds = 0;    ///< SMC
  double fit_seconds = 0;           ///< SMC: mixture fit of the resampled particles
  double sampling_seconds = 0;      ///< SMC: the next prior's particles
  double product_seconds = 0;       ///< M+R: prior x measurement
  double reduction_seconds = 0;     ///< M+R
  double effective_sample_size = 0; ///< SMC: (sum w)^2 / sum w^2 of the particle weights
  std::size_t components = 0;       ///< components of the posterior mixture
  std::size_t components_before_reduction = 0;  ///< M+R: N x M
  int threads_requested = 0;        ///< the `threads` option (0 = all)
  int threads_used = 0;             ///< the arena's concurrency (the host arena's, if one was given)
};

/// The concurrency an arena asked for `threads` threads gets (0 = all cores): `threads`, but at most
/// oneTBB's max_allowed_parallelism (the cores, unless a tbb::global_control changes it), so that
/// asking for more threads than cores starts none beyond them and oneTBB prints no warning. Every
/// arena of the library (filters, sweep) is sized by it; results do not depend on the thread count.
int arena_threads(int threads);

/// The interface both filters implement.
class OrientationFilter {
 public:
  virtual ~OrientationFilter() = default;
  /// Fuses one measurement, given as its likelihood mixture over q.
  virtual const StepSummary& step(const BinghamMixture& measurement) = 0;
  /// The current posterior (the uniform distribution before the first step).
  virtual const BinghamMixture& posterior() const = 0;
  /// Measurements fused so far.
  virtual std::size_t steps() const = 0;
  virtual const StepSummary& last_summary() const = 0;
  virtual const char* name() const = 0;
};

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
  /// measurement log-density in float, twice the SIMD lanes; log-weights then carry an absolute error of
  /// ~1e-7 (sum |A| + |log F|) (a few 1e-4 nats at kappa ~ -900), far below the Monte-Carlo noise of
  /// the weights. Measured MAP-error cost: bench/README.md ("float vs double weighting").
  Precision weighting_precision = Precision::float32;
  ResamplingOptions resampling{};
  MixtureFitOptions fit{};
  /// How the next prior's particles are drawn from the fitted posterior (paper: Metropolis-Hastings;
  /// the exact sampler is the default here, cheaper per effective sample).
  MixtureSamplingOptions sampling{};

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

class SmcFilter final : public OrientationFilter {
 public:
  /// Validates the options (std::invalid_argument) and draws the uniform first prior.
  explicit SmcFilter(const SmcOptions& options = {});
  ~SmcFilter() override;

  const StepSummary& step(const BinghamMixture& measurement) override;
  const BinghamMixture& posterior() const override { return posterior_; }
  std::size_t steps() const override { return steps_; }
  const StepSummary& last_summary() const override { return summary_; }
  const char* name() const override { return "smc"; }

  /// The current prior particles (after a step: drawn from the posterior).
  QuaternionSpan<double> particles() const { return particles_.view(); }
  const SmcOptions& options() const { return options_; }

 private:
  SmcOptions options_;
  std::unique_ptr<oneapi::tbb::task_arena> owned_arena_;
  oneapi::tbb::task_arena* arena_ = nullptr;  // owned_arena_ or options_.arena
  std::unique_ptr<MixtureFitter> fitter_;
  Resampler resampler_;
  QuaternionArray<double> particles_;  // prior particles
  QuaternionArray<double> ancestors_;  // posterior particles: the distinct resampled ancestors ...
  std::vector<double> multiplicity_;   // ... and their copy counts
  std::vector<double> log_weights_;
  std::vector<std::uint32_t> offspring_;    // copies of each prior particle
  std::vector<std::size_t> block_offsets_;  // compaction: first output of each particle block
  std::vector<std::size_t> counts_;         // sampling: samples per posterior component
  BinghamMixture posterior_;
  std::size_t steps_ = 0;
  StepSummary summary_;
};

struct MultiplyReduceOptions {
  /// Largest N_max: the reduction keeps n x n tables of the n = N_max x (measurement components)
  /// product components, which must fit size_t (step() checks n itself: std::invalid_argument).
  static constexpr std::size_t kMaxNmax = std::size_t{1} << 24;
  static constexpr std::size_t kMaxProductComponents = std::size_t{1} << 28;
  /// Components kept after each step, N_max (paper: {1, 5, 10}); in [1, kMaxNmax].
  std::size_t n_max = 10;
  /// Threads of the filter's task_arena; 0 = all cores; more than the cores: the cores (arena_threads).
  int threads = 0;
  /// If set, the filter runs its parallel stages in this arena (e.g. the host application's own,
  /// to share its thread budget) instead of creating one; `threads` is then ignored. Not owned: it
  /// must outlive the filter. All oneTBB arenas draw on one process-wide worker pool sized to the
  /// hardware, so the filter's work never adds threads beyond it either way.
  oneapi::tbb::task_arena* arena = nullptr;
  ReductionOptions reduction{};
  /// true: w_ij = alpha_i beta_j Int(B_i B_j) (exact Bayes, eq. 13 normalized). false: drop the
  /// integral, w_ij = alpha_i beta_j, as the paper's C library does — only to show what that costs.
  bool exact_product_weights = true;

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

class MultiplyReduceFilter final : public OrientationFilter {
 public:
  explicit MultiplyReduceFilter(const MultiplyReduceOptions& options = {});
  ~MultiplyReduceFilter() override;

  const StepSummary& step(const BinghamMixture& measurement) override;
  const BinghamMixture& posterior() const override { return posterior_; }
  std::size_t steps() const override { return steps_; }
  const StepSummary& last_summary() const override { return summary_; }
  const char* name() const override { return "mr"; }
  const MultiplyReduceOptions& options() const { return options_; }

 private:
  MultiplyReduceOptions options_;
  std::unique_ptr<oneapi::tbb::task_arena> owned_arena_;
  oneapi::tbb::task_arena* arena_ = nullptr;  // owned_arena_ or options_.arena
  std::unique_ptr<MixtureReducer> reducer_;
  MixtureMultiplier multiplier_;
  BinghamMixture product_;  // prior x measurement, before the reduction (storage reused)
  std::size_t reserved_product_ = 0;  // components product_, multiplier_ and reducer_ have room for
  BinghamMixture posterior_;
  std::size_t steps_ = 0;
  StepSummary summary_;
};

}  // namespace bmm
