#pragma once
// The SMC filter's resampling stage (paper II.C.2): weighted particles in, the resampled set out.
//
// The resampled set of M offspring is given as its distinct ancestors and their copy counts (a copy
// count is a multiplicity: the same sample set), in particle order. That is what the next stage, the
// mixture fit, needs: copies of one particle are one sample to it (a component needs several distinct
// ones), and no M-particle gather is done.
//
// ParticleResampler is the interface a user implements to replace the stage; SchemeResampler, the
// built-in stage, runs one of the four schemes of resampling.hpp (systematic by default).
#include "bmm/engine/resampling.hpp"
#include "bmm/kernels/soa.hpp"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace bmm {

/// The resampled particle set: distinct ancestors with their copy counts. Views into the stage's own
/// buffers, valid until its next resample() or reserve().
struct ResampledSet {
  QuaternionSpan<double> particles;      ///< the distinct ancestors, in particle order
  std::span<const double> multiplicity;  ///< copies of each (>= 1), summing to the offspring count
};

/// The interface of the resampling stage. The filter calls it from inside its oneTBB arena (so TBB
/// work of the stage runs on the filter's threads), one call at a time: a stage object serves one
/// filter. A stage that throws must leave its caller's inputs untouched (the filter then keeps its
/// state from before the step).
class ParticleResampler {
 public:
  virtual ~ParticleResampler() = default;

  /// Allocates (and touches) the work space and output buffers for up to `particles` particles, so
  /// that resample() of up to that many allocates nothing. The filter calls it once, at
  /// construction, inside its arena.
  virtual void reserve(std::size_t particles) = 0;

  /// Resamples `particles` (equal prior weights) by their `log_weights` (one per particle, finite or
  /// -inf, any offset) into particles.size() offspring, returned as distinct ancestors with copy
  /// counts. The same (particles, log-weights, seed) must give the same set on any thread count.
  virtual ResampledSet resample(QuaternionSpan<double> particles, std::span<const double> log_weights,
                                std::uint64_t seed) = 0;

  /// What the last resample() did (effective_sample_size is reported in the filter's StepSummary).
  virtual const ResamplingSummary& summary() const = 0;
  /// A short static name, e.g. "systematic".
  virtual const char* name() const = 0;
};

/// The built-in stage: a Resampler's copy counts (Resampler::offspring_counts, stream 0 of the seed),
/// then the copied particles compacted block by block (the resampler's blocks, in parallel) into
/// the distinct ancestors and their counts. Bit-identical on any thread count.
class SchemeResampler final : public ParticleResampler {
 public:
  /// Validates `options` (std::invalid_argument with the reason).
  explicit SchemeResampler(const ResamplingOptions& options = {});

  void reserve(std::size_t particles) override;
  ResampledSet resample(QuaternionSpan<double> particles, std::span<const double> log_weights,
                        std::uint64_t seed) override;
  const ResamplingSummary& summary() const override { return summary_; }
  const char* name() const override { return to_string(resampler_.options().scheme); }
  const ResamplingOptions& options() const { return resampler_.options(); }

 private:
  Resampler resampler_;
  QuaternionArray<double> ancestors_;       // distinct ancestors, + one scratch slot per block
  std::vector<double> multiplicity_;        // their copy counts, + one scratch slot per block
  std::vector<std::uint32_t> offspring_;    // copies of each particle
  std::vector<std::size_t> block_offsets_;  // first output of each particle block
  std::size_t reserved_ = 0;                // particles the buffers have room for
  ResamplingSummary summary_;
};

/// The built-in stage for `options` (validated: std::invalid_argument).
std::unique_ptr<ParticleResampler> make_particle_resampler(const ResamplingOptions& options = {});

}  // namespace bmm
