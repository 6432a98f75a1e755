#pragma once
// The interface of the two sequential fusion filters of the paper (II.C) and what a step reports.
//
// The paper's static object (eq. 6): p(q | z_0..z_t) ∝ p(z_t | q) p(q | z_0..z_{t-1}), with the
// measurement likelihood p(z_t | q) given as a Bingham mixture over q (models/measurement_models.hpp
// turns a measurement into one, eqs. 8-11). The first prior is uniform, or one the caller gives
// (reset(prior)). A moving object adds a prediction between steps, predict(u, noise): the state
// moves as x_t = n_t o u_t o x_{t-1} with a known rotation u_t and process noise n_t
// (models/motion.hpp); without predict() a filter is the paper's.
//
// Each filter is a composition of stages (smc_filter.hpp, multiply_reduce_filter.hpp), each an
// interface a user can implement and inject; the built-in stages are chosen by value in the options.
// A filter runs its stages inside its own oneTBB task_arena, or one the host application passes in.
// Same seed, same result, on any thread count.
//
// Lifecycle and guarantees:
//   - construction validates everything and allocates every buffer of the step path (stages
//     included, through their reserve()); after the first step a step allocates nothing;
//   - step() has the strong guarantee: if a stage throws, the filter is as it was before the step
//     (posterior, particles, steps(), last_summary()) and the exception propagates;
//   - predict() has the same guarantees as step(): no allocation after the first step, strong
//     exception guarantee, same seed same result on any thread count;
//   - reset() returns to the uniform prior and reset(prior) starts from a given prior mixture, both
//     without allocating (for a prior of at most prior_capacity() components); after reset() a
//     filter repeats the results of a newly constructed one.
#include "bmm/engine/mixture_fit.hpp"
#include "bmm/engine/reduction.hpp"
#include "bmm/engine/resampling.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_sampling.hpp"

#include <cstddef>

namespace bmm {

/// What one step did. Times are wall-clock seconds; stages a filter does not have stay 0 (their
/// summaries default-constructed).
struct StepSummary {
  std::size_t step = 0;             ///< 1 for the first measurement after construction or reset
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
  ResamplingSummary resampling{};   ///< SMC: the resampling stage's own summary
  MixtureFitSummary fit{};          ///< SMC: the fitter's own summary
  MixtureSamplingSummary sampling{};  ///< SMC: the prior sampler's own summary
  ReductionSummary reduction{};     ///< M+R: the reducer's own summary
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
  /// Fuses one measurement, given as its likelihood mixture over q. Strong guarantee (file comment).
  virtual const StepSummary& step(const BinghamMixture& measurement) = 0;
  /// Moves the state by a known rotation `u` (unit quaternion, validated) and process noise `noise`
  /// (any Bingham; gaussian_noise(kp) is the isotropic one about the identity): x -> n o u o x with n
  /// ~ noise, before the next step. Any number of predictions may come between two steps.
  virtual void predict(const Quaternion& u, const Bingham& noise) = 0;
  /// The known rotation alone, without process noise: x -> u o x, exactly (no random numbers).
  virtual void predict(const Quaternion& u) = 0;
  /// Back to the uniform prior, steps() = 0: the filter then repeats a new filter's results.
  virtual void reset() = 0;
  /// Starts again from `prior` (non-empty; it becomes posterior() until the next step), steps() = 0.
  /// Allocation-free when prior.size() <= prior_capacity().
  virtual void reset(const BinghamMixture& prior) = 0;
  /// The most prior components reset(prior) takes without allocating.
  virtual std::size_t prior_capacity() const = 0;
  /// The current posterior (the prior before the first step).
  virtual const BinghamMixture& posterior() const = 0;
  /// Measurements fused since construction or the last reset.
  virtual std::size_t steps() const = 0;
  virtual const StepSummary& last_summary() const = 0;
  virtual const char* name() const = 0;
};

}  // namespace bmm
