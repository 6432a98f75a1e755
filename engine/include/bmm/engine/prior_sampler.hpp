#pragma once
// The SMC filter's last stage (paper II.C.2): the next prior's M particles, drawn from the fitted
// posterior mixture.
//
// PriorSampler is the interface a user implements to replace the stage; MixturePriorSampler, the
// built-in stage, is bmm::sample of mixture_sampling.hpp (exact Bingham sampler by default, or
// Metropolis-Hastings as in the paper).
#include "bmm/kernels/soa.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_sampling.hpp"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace bmm {

/// The interface of the prior-sampling stage. Called from inside the filter's oneTBB arena, one call
/// at a time (a stage object serves one filter). A stage that throws must leave its inputs
/// untouched; `out` is the filter's scratch and may be partly written.
class PriorSampler {
 public:
  virtual ~PriorSampler() = default;

  /// Allocates the work space for posteriors of up to `max_components` components, so that sample()
  /// of those allocates nothing. The filter calls it once, at construction, inside its arena.
  virtual void reserve(std::size_t max_components) = 0;

  /// Fills `out` (out.size() = M particles, unit quaternions) with draws from `posterior` (non-empty).
  /// The same (posterior, seed) must give the same particles on any thread count.
  virtual void sample(const BinghamMixture& posterior, std::uint64_t seed, MutableQuaternionSpan<double> out) = 0;

  /// What the last sample() did.
  virtual const MixtureSamplingSummary& summary() const = 0;
  /// A short static name, e.g. "exact".
  virtual const char* name() const = 0;
};

/// The built-in stage: bmm::sample(posterior, seed, out, counts, options) with its component counts
/// in a buffer of its own.
class MixturePriorSampler final : public PriorSampler {
 public:
  /// Validates `options` (std::invalid_argument with the reason).
  explicit MixturePriorSampler(const MixtureSamplingOptions& options = {});

  void reserve(std::size_t max_components) override;
  void sample(const BinghamMixture& posterior, std::uint64_t seed, MutableQuaternionSpan<double> out) override;
  const MixtureSamplingSummary& summary() const override { return summary_; }
  /// "exact" or "metropolis_hastings".
  const char* name() const override;
  const MixtureSamplingOptions& options() const { return options_; }

 private:
  MixtureSamplingOptions options_;
  std::vector<std::size_t> counts_;  // samples per posterior component
  MixtureSamplingSummary summary_;
};

/// The built-in stage for `options` (validated: std::invalid_argument).
std::unique_ptr<PriorSampler> make_prior_sampler(const MixtureSamplingOptions& options = {});

}  // namespace bmm
