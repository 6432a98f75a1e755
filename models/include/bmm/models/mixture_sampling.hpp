#pragma once
// Drawing samples from a Bingham mixture (paper eq. 5), deterministic for a seed on any thread count.
//
// 1. Component counts by systematic allocation: with one uniform u in (0, 1) (PCG stream
//    kAllocationStream of the seed) and the cumulative weights C_i = n (alpha_1 + ... + alpha_i)
//    (C_N set to n exactly), component i gets the number of points u + k, k = 0..n-1, in
//    [C_{i-1}, C_i):
//
//      n_i = ceil(C_i - u) - ceil(C_{i-1} - u),   sum_i n_i = n,   |n_i - n alpha_i| < 1,
//
//    and E[n_i] = n alpha_i, so the mixture is sampled without bias and with less variance than
//    multinomial component choice (the counts are not random beyond the one u).
// 2. Component i fills its slice out[o_i, o_i + n_i), o_i = n_1 + ... + n_{i-1}, with bmm::sample
//    (either Bingham sampler, sampling.hpp) using block numbers (i << 32) + b for its blocks b
//    (first_stream = i << 32; block number B draws the pcg32 streams 8 B + j, j < 8, see
//    sampling.hpp), so components draw disjoint streams of the one seed. Components run
//    TBB-parallel and each call is also parallel over its blocks (nested: a mixture of many small
//    components spreads over the components, one large component over its blocks); every output
//    depends on (seed, n, weights, options) only.
//
// The samples come grouped by component, in component order (not shuffled): fine for Monte-Carlo
// sums and for a MAP search; a caller that needs exchangeable order (e.g. a subsequence) permutes.
#include "bmm/kernels/soa.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/sampling.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace bmm {

struct MixtureSamplingOptions {
  /// The Bingham sampler for every component (exact: Kent-Ganeiber-Mardia; metropolis_hastings:
  /// Glover's ACG-proposal chain).
  SamplingMethod method = SamplingMethod::exact;
  /// MH only: discarded states at the start of each chain; in [0, 1e6].
  int burn_in = 100;
  /// MH only: keep every thinning-th state; in [1, 1e4].
  int thinning = 1;
  /// Samples per block (kSamplingLanes pcg32 streams and MH chains) within a component; >= 1.
  std::size_t block_size = 4096;

  /// The options of component `component`'s bmm::sample call: first_stream = component << 32.
  SamplingOptions component_options(std::size_t component) const;

  /// Empty if valid, otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// PCG64 stream of the seed (bmm::fill_uniform, a different generator from the samplers' pcg32
/// lanes) that draws the allocation uniform u.
inline constexpr std::uint64_t kAllocationStream = std::uint64_t{1} << 63;
/// Largest number of components sample() accepts, so that the block numbers (i << 32) + b stay
/// below bmm::kSamplingBlockLimit = 2^60; each component also gets at most 2^32 blocks.
inline constexpr std::size_t kMaxSampledComponents = std::size_t{1} << 28;

/// The systematic-allocation counts n_i above for the uniform u in (0, 1): weights finite, >= 0,
/// with a positive sum (normalized here), counts.size() == weights.size(); throws
/// std::invalid_argument otherwise. Deterministic, no allocation.
void systematic_counts(std::span<const double> weights, std::size_t n, double u, std::span<std::size_t> counts);

/// The counts sample(m, seed, out) uses for n = out.size(): systematic_counts with u from stream
/// kAllocationStream of `seed`.
void component_counts(const BinghamMixture& m, std::size_t n, std::uint64_t seed, std::span<std::size_t> counts);
std::vector<std::size_t> component_counts(const BinghamMixture& m, std::size_t n, std::uint64_t seed);

/// What a mixture sampling run did, summed over components in component order.
struct MixtureSamplingSummary {
  std::size_t samples = 0;
  /// Components that received at least one sample.
  std::size_t components_sampled = 0;
  std::uint64_t proposals = 0;
  std::uint64_t accepted = 0;
  double acceptance_rate() const {
    return proposals == 0 ? 1.0 : static_cast<double>(accepted) / static_cast<double>(proposals);
  }
};

/// Fills `out` with out.size() samples from `m` (grouped by component, see above); `counts`
/// (size m.size()) receives the n_i. Throws std::invalid_argument on invalid options, unequal
/// component spans, a counts span of the wrong size, more than kMaxSampledComponents components
/// or more than 2^32 blocks (n / block_size) for one component, std::logic_error on an empty
/// mixture. No heap allocation.
MixtureSamplingSummary sample(const BinghamMixture& m, std::uint64_t seed, MutableQuaternionSpan<double> out,
                              std::span<std::size_t> counts, const MixtureSamplingOptions& options = {});

/// Convenience: n samples in a new array (counts discarded).
QuaternionArray<double> sample(const BinghamMixture& m, std::size_t n, std::uint64_t seed,
                               const MixtureSamplingOptions& options = {});

}  // namespace bmm
