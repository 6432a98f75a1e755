#pragma once
// Private to the sample-consensus fitter (the algorithm is at the top of
// bmm/engine/mixture_fit.hpp): its work space, the remaining samples in fixed blocks, and the
// steps of a round that live in their own files: candidates (consensus_candidates.cpp) and the
// classification of the remaining samples (consensus_classify.cpp). The driver is
// sample_consensus.cpp.
#include "mixture_fit_support.hpp"
#include "random_stream.hpp"

#include <tbb/task_arena.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace bmm::fit_impl {

/// Newton tolerance of candidate fits (FitOptions::tolerance, relative gradient): candidates are
/// only scored and classify samples; components get the full FitOptions.
constexpr double kCandidateFitTolerance = 1e-6;
/// Most weight of one scoring-subset entry, in draws (kMinimalSubset). Why a cap: a sample drawn
/// many times (one resampled particle holding 20% of the weight) would otherwise outweigh the
/// other inliers of any candidate near it — a refit collapses onto it (a needle) — or pull a
/// candidate across to it from a real component 90 deg away (docs/mixture-fit.md). Its full weight
/// still counts where weights are estimated: in the classification of all samples.
constexpr double kMaxScoringEntryWeight = static_cast<double>(kMinimalSubset);
/// Seed of the fixed uniform reference points of the contrast test (a quadrature set, not part of
/// any fit's randomness).
constexpr std::uint64_t kReferenceSeed = 0x6a09e667f3bcc908ULL;

// ---------------------------------------------------------------------------------------------
// Sample sets.

/// The samples a consensus round works on, in the fixed blocks of the parallel passes: block b
/// holds count[b] samples at positions [b kBlock, b kBlock + count[b]) of q and w. Removing a
/// component's inliers compacts every block in place of the next buffer, so the work split (and
/// hence every sum) never depends on the thread count, and no separate compaction pass is needed.
struct Blocks {
  QuaternionSpan<double> q;
  std::span<const double> w;  // empty: all 1
  std::span<const std::size_t> count;
  std::span<const double> block_weight;  // sum of w over each block
  /// Weighted: the running sum of w from the block's first sample (prefix[i] = w[b kBlock] + ... +
  /// w[i], in that order; the last is block_weight[b]): the scoring draw's search needs no add chain.
  std::span<const double> prefix;
  std::size_t total = 0;
  double weight(std::size_t i) const { return w.empty() ? 1.0 : w[i]; }
};

/// Owning storage for Blocks (capacity: the input's number of blocks times kBlock).
struct BlockBuffer {
  QuaternionArray<double> q;
  AlignedVector<double> weight, prefix;
  std::vector<std::size_t> count;
  std::vector<double> block_weight;

  void reserve(std::size_t n_blocks, bool weighted) {
    if (q.size() < n_blocks * kBlock) q.resize(n_blocks * kBlock);
    if (weighted && weight.size() < n_blocks * kBlock) weight.resize(n_blocks * kBlock);
    if (weighted && prefix.size() < n_blocks * kBlock) prefix.resize(n_blocks * kBlock);
    count.assign(n_blocks, 0);
    block_weight.assign(n_blocks, 0.0);
  }
  Blocks view(bool weighted, std::size_t total) const {
    return {q.view(),
            weighted ? std::span<const double>(weight) : std::span<const double>(),
            count,
            block_weight,
            weighted ? std::span<const double>(prefix) : std::span<const double>(),
            total};
  }
};

struct ConsensusWorkspace {
  /// Fixed uniform quaternions for rho (the contrast test).
  QuaternionArray<double> reference;
  std::vector<double> reference_log_density;

  /// Remaining samples, ping-pong: a round reads one and writes its outliers to the other.
  BlockBuffer sets[2];
  std::vector<std::size_t> input_count;  // block counts of the caller's contiguous input
  std::vector<double> input_weight;      // and its block weights
  std::vector<double> input_prefix;      // and its running weight sums per block (see Blocks)

  /// The round's scoring subset, its weights, its cumulative weights and source indices.
  QuaternionArray<double> scoring;
  std::vector<double> scoring_weight, scoring_cumulative;
  std::vector<std::size_t> scoring_index;

  struct Trial {
    Bingham candidate;
    double score = -std::numeric_limits<double>::infinity();
    bool valid = false;
  };
  std::vector<Trial> trials;

  struct Scratch {
    std::vector<double> closeness, log_density, factor;
    std::vector<std::uint32_t> order, edge;
    std::vector<std::uint8_t> bucket;
    std::vector<unsigned char> mask, previous_mask;
  };
  /// One scratch per thread slot of the calling arena (this_task_arena::current_thread_index()),
  /// sized before each parallel region and pre-grown by reserve(): unlike thread-local storage, no
  /// thread allocates its scratch on first use in the middle of a fit.
  std::vector<Scratch> scratch;
  Scratch& local() { return scratch[static_cast<std::size_t>(tbb::this_task_arena::current_thread_index())]; }
  void ensure_slots() {
    const auto slots = static_cast<std::size_t>(tbb::this_task_arena::max_concurrency());
    if (scratch.size() < slots) scratch.resize(slots);
  }
  std::vector<int> finalists;
  std::vector<InputBlock> input_blocks;
  /// The result under construction: Bingham components and weights (the uniform one last).
  std::vector<Bingham> components;
  std::vector<double> component_weights;

  struct BlockResult {
    Moments inliers;
    double outlier_weight = 0;
  };
  std::vector<BlockResult> blocks;
};

/// The scoring subset of a round: samples and their weights.
struct ScoringSet {
  QuaternionSpan<double> q;
  std::span<const double> w;
};

/// What the trials and finalists of one round share.
struct Round {
  ScoringSet scoring;
  /// Neighbourhood of the local subsets (0: uniform subsets).
  std::size_t k_near = 0;
  std::uint64_t seed = 0;
  /// The round's first PCG stream (trial t uses stream0 + 1 + t).
  std::uint64_t stream0 = 0;
  /// The inlier floor tau and the scoring level tau_s.
  double tau = 0, tau_score = 0;
  const FitOptions* candidate_fit = nullptr;
};

// consensus_candidates.cpp

/// Fills the round's scoring subset from `src` (see the .cpp); returns its size (entries).
std::size_t draw_scoring_subset(ConsensusWorkspace& work, const Blocks& src, double src_weight, std::size_t m,
                                RandomStream& rng);
/// Trial t: a random (local) subset of the scoring subset, its Bingham fit, refined and scored
/// into work.trials[t] (valid = false when the subset is degenerate).
void run_trial(ConsensusWorkspace& work, const Round& round, const SampleConsensusOptions& o, int t);
/// Refits b on its inliers {log b > tau} in the scoring subset until the inlier set stops changing,
/// at most `passes` times (a pass needs kMinimalSubset inliers and a successful fit, else b stays).
Bingham refine(Bingham b, const ScoringSet& S, double tau, int passes, const FitOptions& fit,
               ConsensusWorkspace::Scratch& scratch);
/// Glover's floored log-likelihood above tau_s: sum_j w_j max(0, log b(x_j) - tau_s).
double score(const Bingham& b, const ScoringSet& S, double tau_s, ConsensusWorkspace::Scratch& scratch);

// consensus_classify.cpp

/// Classifies every remaining sample of `src` by log b > tau (coef: b's coefficients): the
/// inliers' moments are returned, the outliers written, block by block, to `dst` (the next round's
/// samples if the component is accepted); `outlier_weight` is their weight.
Moments classify(ConsensusWorkspace& work, const Blocks& src, bool weighted, const QuadraticFormCoefficients<double>& coef,
                 double tau, BlockBuffer& dst, double& outlier_weight);
/// rho of the contrast test: the share of the fixed uniform reference points where log b > tau.
double inlier_region_share(ConsensusWorkspace& work, const QuadraticFormCoefficients<double>& coef, double tau);

}  // namespace bmm::fit_impl
