#pragma once
// The multiply & reduce filter (paper II.C.1): posterior = the exact product of the prior and
// measurement mixtures (eq. 13, weights carrying each pair's integral), reduced to N_max components
// (MixtureReducer; built-in: Runnalls, eq. 14). The reducer is injectable (MultiplyReduceStages);
// the rest of orientation_filter.hpp's contract holds for any reducer that keeps its own.
#include "bmm/engine/orientation_filter.hpp"
#include "bmm/engine/reduction.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_product.hpp"

#include <oneapi/tbb/task_arena.h>

#include <cstddef>
#include <memory>
#include <string>

namespace bmm {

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
  /// The built-in reducer (used unless MultiplyReduceStages::reducer is given).
  ReductionOptions reduction{};
  /// true: w_ij = alpha_i beta_j Int(B_i B_j) (exact Bayes, eq. 13 normalized). false: drop the
  /// integral, w_ij = alpha_i beta_j, as the older C library did — only to show what that costs.
  bool exact_product_weights = true;
  /// Measurement components the filter reserves room for when it is constructed: the product of up to
  /// n_max x measurement_capacity components, the multiplier's, the reducer's and the posterior's work
  /// space, sized and faulted in once, so that no step with a measurement of at most this many
  /// components ever allocates, the first included (a real-time loop sets it to its model's largest
  /// measurement, e.g. 28 for the view model). 0: reserved by the first step and again by any step
  /// whose measurement is larger than any before. n_max x measurement_capacity must be at most
  /// kMaxProductComponents.
  std::size_t measurement_capacity = 0;

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// A reducer a user supplies instead of the built-in one (null: built from the options). The filter
/// shares ownership; a reducer must serve one filter at a time.
struct MultiplyReduceStages {
  std::shared_ptr<MixtureReducer> reducer;
};

class MultiplyReduceFilter final : public OrientationFilter {
 public:
  /// Validates the options (std::invalid_argument) and builds the reducer if none is given. The
  /// product's storage is reserved here for options.measurement_capacity measurement components
  /// (reserve()), else by the first step (its size depends on the measurement's).
  explicit MultiplyReduceFilter(const MultiplyReduceOptions& options = {}, MultiplyReduceStages stages = {});
  ~MultiplyReduceFilter() override;

  const StepSummary& step(const BinghamMixture& measurement) override;
  /// Room for measurements of up to `measurement_components` components (the product of n_max x that
  /// many, the multiplier's and the reducer's work space), allocated now if more than before: after
  /// it, a step with such a measurement allocates nothing. std::invalid_argument if the product
  /// would exceed kMaxProductComponents; a smaller size than before changes nothing.
  void reserve(std::size_t measurement_components);
  /// The posterior becomes predict(posterior(), u, noise) (models/motion.hpp: each component rotated
  /// exactly and composed with the noise by the second moment; weights unchanged).
  void predict(const Quaternion& u, const Bingham& noise) override;
  /// The posterior becomes rotated(posterior(), u): each component's basis turned, exactly.
  void predict(const Quaternion& u) override;
  void reset() override;
  void reset(const BinghamMixture& prior) override;
  /// n_max: the posterior's storage.
  std::size_t prior_capacity() const override { return options_.n_max; }
  const BinghamMixture& posterior() const override { return posterior_; }
  std::size_t steps() const override { return steps_; }
  const StepSummary& last_summary() const override { return summary_; }
  const char* name() const override { return "mr"; }
  const MultiplyReduceOptions& options() const { return options_; }
  const MixtureReducer& reducer() const { return *reducer_; }

 private:
  MultiplyReduceOptions options_;
  std::unique_ptr<oneapi::tbb::task_arena> owned_arena_;
  oneapi::tbb::task_arena* arena_ = nullptr;  // owned_arena_ or options_.arena
  std::shared_ptr<MixtureReducer> reducer_;
  MixtureMultiplier multiplier_;
  BinghamMixture product_;  // prior x measurement, before the reduction (storage reused)
  std::size_t reserved_product_ = 0;  // components product_, multiplier_ and reducer_ have room for
  // Room for a product of prior x measurement components (std::invalid_argument beyond 2^28); in the arena.
  void reserve_product(std::size_t prior_components, std::size_t measurement_components);
  BinghamMixture posterior_;
  BinghamMixture next_posterior_;  // the step's reduction, swapped in when the step succeeds
  std::size_t steps_ = 0;
  StepSummary summary_;
};

}  // namespace bmm
