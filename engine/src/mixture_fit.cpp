// Mixture fitting: Glover's greedy sample consensus and EM (formulas and constants in
// bmm/engine/mixture_fit.hpp).
#include "bmm/engine/mixture_fit.hpp"

#include "bmm/kernels/bingham_kernel.hpp"
#include "bmm/models/sampling.hpp"
#include "format_number.hpp"
#include "random_stream.hpp"
#include "simd_block.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <utility>
#include <vector>

namespace bmm {
namespace {

using detail::format_number;
using Batch = simd::Batch<double>;
constexpr std::size_t kWidth = Batch::size;

/// log of the uniform density on S^3, log(1 / (2 pi^2)).
const double kLogUniform = -std::log(2.0 * std::numbers::pi * std::numbers::pi);

/// Samples per task of every parallel pass. Fixed (never derived from the thread count), and the
/// per-block partial sums are combined in block order: results are identical on any thread count.
constexpr std::size_t kBlock = 2048;
/// EM skips exp(x) for registers with every x < -kExpCutoff (e^-50 = 2e-22 < eps / 2).
constexpr double kExpCutoff = 50;
/// Newton tolerance of candidate fits (FitOptions::tolerance, relative gradient).
constexpr double kCandidateFitTolerance = 1e-6;
/// The fewest samples whose 4 x 4 scatter has full rank (finite ML concentrations).
constexpr std::size_t kMinimalSubset = 4;
/// Most weight of one scoring-subset entry, in draws (kMinimalSubset). Why a cap: a sample drawn
/// many times (one resampled particle holding 20% of the weight) would otherwise outweigh the
/// other inliers of any candidate near it — a refit collapses onto it (a needle) — or pull a
/// candidate across to it from a real component 90 deg away (measured: A 70%, such a sample 20%, B
/// 10%: without the cap A merged with it, or B did and was rejected with it; with 1 or 4, A and B
/// found, the sample's 20% uniform, 3 of 3 seeds). Its full weight still counts where weights are
/// estimated: in the classification of all samples.
constexpr double kMaxScoringEntryWeight = static_cast<double>(kMinimalSubset);
/// PCG streams of one consensus round: stream r * kStreamsPerRound draws the scoring subset,
/// r * kStreamsPerRound + 1 + t is trial t (trials_per_round < kStreamsPerRound, validated).
constexpr std::uint64_t kStreamsPerRound = std::uint64_t{1} << 16;
/// EM's k-means++ seeding uses streams from here on (far above any consensus round's).
constexpr std::uint64_t kEmStreamBase = std::uint64_t{1} << 48;
/// Seed of the fixed uniform reference points of the contrast test (a quadrature set, not part of
/// any fit's randomness).
constexpr std::uint64_t kReferenceSeed = 0x6a09e667f3bcc908ULL;

std::size_t blocks_of(std::size_t n) { return (n + kBlock - 1) / kBlock; }

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// ---------------------------------------------------------------------------------------------
// Weighted second moments: weight = sum f, s = sum f (ww, wx, wy, wz, xx, xy, xz, yy, yz, zz).

struct Moments {
  double weight = 0;
  double squares = 0;  // sum f^2
  std::array<double, 10> s{};
  std::size_t count = 0;  // samples with f > 0

  void add(const Moments& o) {
    weight += o.weight;
    squares += o.squares;
    for (int k = 0; k < 10; ++k) s[k] += o.s[k];
    count += o.count;
  }
  /// Kish's effective number of samples (sum f)^2 / sum f^2: the number of distinct samples when
  /// the weights are their multiplicities and equal, fewer when a few samples carry most weight.
  double effective_count() const { return squares > 0 ? weight * weight / squares : 0.0; }
  /// The scatter matrix sum f x x^T / sum f, scaled to unit trace (samples are unit only within
  /// kUnitNormTolerance), as fit_bingham(Matrix4d) expects.
  Eigen::Matrix4d scatter() const {
    Eigen::Matrix4d S;
    S << s[0], s[1], s[2], s[3], s[1], s[4], s[5], s[6], s[2], s[5], s[7], s[8], s[3], s[6], s[8], s[9];
    return S / S.trace();
  }
};

/// Adds f[i] * monomials(q[i]) for i < q.size() (SIMD; the tail through a zero-padded register).
void accumulate_moments(QuaternionSpan<double> q, const double* f, Moments& m) {
  const std::size_t n = q.size();
  std::array<Batch, 12> acc;
  acc.fill(Batch(0.0));
  std::size_t count = 0;
  auto body = [&](const Batch& w, const Batch& x, const Batch& y, const Batch& z, const Batch& c) {
    const Batch cw = c * w, cx = c * x, cy = c * y;
    acc[0] = xsimd::fma(cw, w, acc[0]);
    acc[1] = xsimd::fma(cw, x, acc[1]);
    acc[2] = xsimd::fma(cw, y, acc[2]);
    acc[3] = xsimd::fma(cw, z, acc[3]);
    acc[4] = xsimd::fma(cx, x, acc[4]);
    acc[5] = xsimd::fma(cx, y, acc[5]);
    acc[6] = xsimd::fma(cx, z, acc[6]);
    acc[7] = xsimd::fma(cy, y, acc[7]);
    acc[8] = xsimd::fma(cy, z, acc[8]);
    acc[9] = xsimd::fma(c * z, z, acc[9]);
    acc[10] += c;
    acc[11] = xsimd::fma(c, c, acc[11]);
  };
  std::size_t i = 0;
  for (; i + kWidth <= n; i += kWidth)
    body(Batch::load_unaligned(q.w.data() + i), Batch::load_unaligned(q.x.data() + i),
         Batch::load_unaligned(q.y.data() + i), Batch::load_unaligned(q.z.data() + i),
         Batch::load_unaligned(f + i));
  if (i < n) {
    alignas(64) double t[5][kWidth] = {};
    for (std::size_t j = 0; i + j < n; ++j) {
      t[0][j] = q.w[i + j];
      t[1][j] = q.x[i + j];
      t[2][j] = q.y[i + j];
      t[3][j] = q.z[i + j];
      t[4][j] = f[i + j];
    }
    body(Batch::load_aligned(t[0]), Batch::load_aligned(t[1]), Batch::load_aligned(t[2]),
         Batch::load_aligned(t[3]), Batch::load_aligned(t[4]));
  }
  for (std::size_t j = 0; j < n; ++j) count += f[j] > 0;
  alignas(64) double lanes[kWidth];
  for (int k = 0; k < 12; ++k) {
    acc[k].store_aligned(lanes);
    double sum = 0;
    for (std::size_t j = 0; j < kWidth; ++j) sum += lanes[j];  // fixed order: deterministic
    if (k < 10)
      m.s[k] += sum;
    else if (k == 10)
      m.weight += sum;
    else
      m.squares += sum;
  }
  m.count += count;
}

QuadraticFormCoefficients<double> coefficients_of(const Bingham& b, double log_weight = 0) {
  auto c = QuadraticFormCoefficients<double>::from_parameter_matrix(b.parameter_matrix(), b.log_normalizer());
  c.offset += log_weight;
  return c;
}

bool is_uniform(const Bingham& b) { return b.kappa().isZero(0.0); }

// ---------------------------------------------------------------------------------------------
// Input validation, once per fit (the passes below trust their input).

struct InputInfo {
  double total_weight = 0;
  std::size_t positive = 0;    // samples of positive weight
  std::size_t duplicates = 0;  // samples equal to the one before them (exact copies, adjacent)
};

/// Per-block tallies of validate_input.
struct InputBlock {
  std::size_t bad = 0, positive = 0, duplicates = 0;
  double weight = 0;
};

/// Also fills `block_weights` (if given) with the weight sum of each kBlock block and `prefix` (if
/// given, n entries) with the running weight sums from each block's first sample.
InputInfo validate_input(const char* where, QuaternionSpan<double> q, std::span<const double> weights,
                         std::vector<InputBlock>& blocks, std::vector<double>* block_weights = nullptr,
                         double* prefix = nullptr) {
  const std::size_t n = q.size();
  // The message prefix, built only when there is an error (the fit is on an allocation-free path).
  const auto f = [where] { return std::string("bmm::") + where + ": "; };
  if (q.x.size() != n || q.y.size() != n || q.z.size() != n)
    throw std::invalid_argument(f() + "sample component arrays have sizes w=" + std::to_string(n) + " x=" +
                                std::to_string(q.x.size()) + " y=" + std::to_string(q.y.size()) + " z=" +
                                std::to_string(q.z.size()) + ", expected all equal");
  if (n == 0) throw std::invalid_argument(f() + "no samples (expected at least one)");
  if (!weights.empty() && weights.size() != n)
    throw std::invalid_argument(f() + std::to_string(weights.size()) + " weights for " + std::to_string(n) +
                                " samples (expected one per sample, or none for equal weights)");
  // |q| within kUnitNormTolerance of 1, tested on |q|^2 (no square root in the loop).
  const double lo = (1 - kUnitNormTolerance) * (1 - kUnitNormTolerance);
  const double hi = (1 + kUnitNormTolerance) * (1 + kUnitNormTolerance);
  const std::size_t nb = blocks_of(n);
  blocks.assign(nb, InputBlock{});
  tbb::parallel_for(std::size_t{0}, nb, [&](std::size_t b) {
    const std::size_t begin = b * kBlock, end = std::min(n, begin + kBlock);
    std::size_t bad = 0, positive = end - begin, duplicates = 0;
    double sum = static_cast<double>(end - begin);
    for (std::size_t i = begin; i < end; ++i) {  // branch-free: vectorizes
      const double n2 = q.w[i] * q.w[i] + q.x[i] * q.x[i] + q.y[i] * q.y[i] + q.z[i] * q.z[i];
      bad += !(n2 >= lo && n2 <= hi);
    }
    for (std::size_t i = std::max<std::size_t>(begin, 1); i < end; ++i)
      duplicates += static_cast<std::size_t>(q.w[i] == q.w[i - 1]) & (q.x[i] == q.x[i - 1]) &
                    (q.y[i] == q.y[i - 1]) & (q.z[i] == q.z[i - 1]);
    if (!weights.empty()) {
      positive = 0;
      sum = 0;
      for (std::size_t i = begin; i < end; ++i) {
        const double w = weights[i];
        const bool ok = w >= 0 && w <= std::numeric_limits<double>::max();
        bad += !ok;
        positive += w > 0;
        sum += ok ? w : 0.0;
        if (prefix) prefix[i] = sum;
      }
    }
    blocks[b] = {bad, positive, duplicates, sum};
  });
  InputInfo info;
  for (std::size_t b = 0; b < nb; ++b) {
    if (blocks[b].bad > 0) {
      for (std::size_t i = b * kBlock;; ++i) {
        const Quaternion s = q[i];
        const double n2 = s.squared_norm();
        if (!(n2 >= lo && n2 <= hi))
          throw std::invalid_argument(f() + "sample " + std::to_string(i) + " = (" + format_number(s.w) + ", " +
                                      format_number(s.x) + ", " + format_number(s.y) + ", " + format_number(s.z) +
                                      ") is not a unit quaternion (|q| = " + format_number(std::sqrt(n2)) +
                                      ", expected within " + format_number(kUnitNormTolerance, 3) + " of 1)");
        const double w = weights.empty() ? 1.0 : weights[i];
        if (!(w >= 0 && w <= std::numeric_limits<double>::max()))
          throw std::invalid_argument(f() + "weight " + std::to_string(i) + " = " + format_number(w) +
                                      " (expected finite and >= 0)");
      }
    }
    info.positive += blocks[b].positive;
    info.duplicates += blocks[b].duplicates;
    info.total_weight += blocks[b].weight;
  }
  if (block_weights) {
    block_weights->resize(nb);
    for (std::size_t b = 0; b < nb; ++b) (*block_weights)[b] = blocks[b].weight;
  }
  if (!(info.total_weight > 0)) throw std::invalid_argument(f() + "the weights sum to zero (expected a positive sum)");
  if (!std::isfinite(info.total_weight))
    throw std::invalid_argument(f() + "the weights sum to " + format_number(info.total_weight) + " (overflow)");
  return info;
}

// ---------------------------------------------------------------------------------------------
// Sample sets.

/// A read-only (samples, weights) pair, contiguous: the caller's input.
struct Source {
  QuaternionSpan<double> q;
  std::span<const double> w;  // empty: all 1
  std::size_t size() const { return q.size(); }
  double weight(std::size_t i) const { return w.empty() ? 1.0 : w[i]; }
};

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

}  // namespace

// =============================================================================================
// Options

std::string SampleConsensusOptions::validate() const {
  const std::string p = "SampleConsensusOptions: ";
  if (trials_per_round < 1 || static_cast<std::uint64_t>(trials_per_round) >= kStreamsPerRound)
    return p + "trials_per_round = " + std::to_string(trials_per_round) + " must be in [1, 65535]";
  if (subset_size < 4 || subset_size > 256)
    return p + "subset_size = " + std::to_string(subset_size) +
           " must be in [4, 256] (4 samples are the fewest with a full-rank scatter matrix)";
  if (scoring_samples < 64 || scoring_samples > (std::size_t{1} << 24))
    return p + "scoring_samples = " + std::to_string(scoring_samples) + " must be in [64, 2^24]";
  if (neighborhood != 0 &&
      (neighborhood < subset_size - 1 || static_cast<std::size_t>(neighborhood) >= scoring_samples))
    return p + "neighborhood = " + std::to_string(neighborhood) +
           " must be 0 (uniform subsets) or in [subset_size - 1, scoring_samples - 1] = [" +
           std::to_string(subset_size - 1) + ", " + std::to_string(scoring_samples - 1) + "]";
  if (!std::isfinite(inlier_log_margin))
    return p + "inlier_log_margin = " + format_number(inlier_log_margin) + " must be finite";
  if (!std::isfinite(score_log_margin))
    return p + "score_log_margin = " + format_number(score_log_margin) + " must be finite";
  if (candidate_refinement_passes < 0 || candidate_refinement_passes > 100)
    return p + "candidate_refinement_passes = " + std::to_string(candidate_refinement_passes) + " must be in [0, 100]";
  if (finalists < 1 || static_cast<std::uint64_t>(finalists) >= kStreamsPerRound)
    return p + "finalists = " + std::to_string(finalists) + " must be in [1, 65535]";
  if (refinement_passes < 0 || refinement_passes > 100)
    return p + "refinement_passes = " + std::to_string(refinement_passes) + " must be in [0, 100]";
  if (min_inliers < 1) return p + "min_inliers must be >= 1";
  if (!(min_weight >= 0 && min_weight < 1))
    return p + "min_weight = " + format_number(min_weight) + " must be in [0, 1)";
  if (!(min_contrast >= 1 && std::isfinite(min_contrast)))
    return p + "min_contrast = " + format_number(min_contrast) + " must be finite and >= 1";
  if (max_components < 1 || max_components > 1000)
    return p + "max_components = " + std::to_string(max_components) + " must be in [1, 1000]";
  if (uniform_reference_points < 256 || uniform_reference_points > (std::size_t{1} << 24))
    return p + "uniform_reference_points = " + std::to_string(uniform_reference_points) + " must be in [256, 2^24]";
  if (const std::string e = fit.validate(); !e.empty()) return p + "fit: " + e;
  return {};
}

std::string EmOptions::validate() const {
  const std::string p = "EmOptions: ";
  if (initialization != EmInitialization::sample_consensus && initialization != EmInitialization::kmeans_plus_plus)
    return p + "initialization is not a known EmInitialization";
  if (initialization == EmInitialization::sample_consensus)
    if (const std::string e = consensus.validate(); !e.empty()) return p + "consensus: " + e;
  if (components < 1 || components > 1000)
    return p + "components = " + std::to_string(components) + " must be in [1, 1000]";
  if (restarts < 1 || restarts > 1000)
    return p + "restarts = " + std::to_string(restarts) + " must be in [1, 1000]";
  if (init_samples < 64 || init_samples > (std::size_t{1} << 24))
    return p + "init_samples = " + std::to_string(init_samples) + " must be in [64, 2^24]";
  if (!(initial_uniform_weight > 0 && initial_uniform_weight < 1))
    return p + "initial_uniform_weight = " + format_number(initial_uniform_weight) + " must be in (0, 1)";
  if (max_iterations < 1) return p + "max_iterations = " + std::to_string(max_iterations) + " must be >= 1";
  if (!(tolerance > 0 && std::isfinite(tolerance)))
    return p + "tolerance = " + format_number(tolerance) + " must be finite and > 0";
  if (!(min_weight >= 0 && min_weight < 1))
    return p + "min_weight = " + format_number(min_weight) + " must be in [0, 1)";
  if (const std::string e = fit.validate(); !e.empty()) return p + "fit: " + e;
  return {};
}

std::string MixtureFitOptions::validate() const {
  switch (method) {
    case MixtureFitMethod::sample_consensus:
      return consensus.validate();
    case MixtureFitMethod::em:
      return em.validate();
  }
  return "MixtureFitOptions: method is not a known MixtureFitMethod";
}

std::size_t max_fitted_components(const MixtureFitOptions& options) {
  // Sample consensus: max_components Binghams + the uniform leftovers. EM keeps or drops its
  // starting components (consensus or k-means++), + its uniform component.
  const auto consensus = [](const SampleConsensusOptions& c) { return static_cast<std::size_t>(std::max(c.max_components, 0)) + 1; };
  if (options.method == MixtureFitMethod::em)
    return options.em.initialization == EmInitialization::sample_consensus
               ? consensus(options.em.consensus) + 1
               : static_cast<std::size_t>(std::max(options.em.components, 0)) + 1;
  return consensus(options.consensus);
}

std::unique_ptr<MixtureFitter> make_mixture_fitter(const MixtureFitOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  if (options.method == MixtureFitMethod::em) return std::make_unique<EmFitter>(options.em);
  return std::make_unique<SampleConsensusFitter>(options.consensus);
}

// =============================================================================================
// Sample consensus

struct SampleConsensusFitter::Workspace {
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

SampleConsensusFitter::SampleConsensusFitter(const SampleConsensusOptions& options)
    : options_(options), work_(std::make_unique<Workspace>()) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
  // K = 0 with the exact sampler: i.i.d. uniform on S^3 (acceptance 1).
  work_->reference = sample(Bingham::uniform(), options_.uniform_reference_points, kReferenceSeed);
  work_->reference_log_density.resize(options_.uniform_reference_points);
}

void SampleConsensusFitter::reserve(std::size_t max_samples, bool weighted) {
  const std::size_t nb = blocks_of(max_samples);
  for (BlockBuffer& set : work_->sets) set.reserve(nb, weighted);  // zero-filled: pages touched
  work_->input_count.reserve(nb);
  work_->input_weight.reserve(nb);
  if (weighted) work_->input_prefix.reserve(max_samples);
  work_->blocks.reserve(nb);
  const std::size_t m = std::min(max_samples, options_.scoring_samples);
  if (work_->scoring.size() < m) work_->scoring.resize(m);
  work_->scoring_weight.reserve(m);
  work_->scoring_cumulative.reserve(m);
  work_->scoring_index.reserve(m);
  work_->trials.resize(static_cast<std::size_t>(options_.trials_per_round));
  work_->finalists.reserve(static_cast<std::size_t>(options_.trials_per_round));
  work_->components.reserve(static_cast<std::size_t>(options_.max_components) + 1);
  work_->component_weights.reserve(static_cast<std::size_t>(options_.max_components) + 1);
  work_->input_blocks.reserve(nb);
  work_->ensure_slots();
  const std::size_t per_thread = std::max(m, kBlock);
  for (Workspace::Scratch& s : work_->scratch) {
    s.closeness.reserve(m);
    s.bucket.reserve(m);
    s.order.reserve(m);
    s.edge.reserve(m);
    s.log_density.reserve(per_thread);
    s.factor.reserve(per_thread);
    s.mask.reserve(m);
    s.previous_mask.reserve(m);
  }
}

SampleConsensusFitter::~SampleConsensusFitter() = default;
SampleConsensusFitter::SampleConsensusFitter(SampleConsensusFitter&&) noexcept = default;
SampleConsensusFitter& SampleConsensusFitter::operator=(SampleConsensusFitter&&) noexcept = default;

namespace {

/// Index j with cumulative[j - 1] <= t < cumulative[j] (cumulative ascending, t in [0, last)).
std::size_t draw_cumulative(const std::vector<double>& cumulative, double t) {
  const auto it = std::upper_bound(cumulative.begin(), cumulative.end(), t);
  return std::min<std::size_t>(static_cast<std::size_t>(it - cumulative.begin()), cumulative.size() - 1);
}

/// Fills the scoring subset from `src`: all of it if it has at most m samples (with their
/// weights, capped at kMaxScoringEntryWeight times their mean), else m stratified draws u_j = (j + U_j) / m with probability proportional to weight
/// (weights then 1: the draw carries them). scoring_index holds each draw's position in src.
/// Repeated draws of one sample (a heavy one: weight above src_weight / m) are merged into one
/// entry, so that the subset's entries are distinct samples, of weight min(draws,
/// kMaxScoringEntryWeight). Returns the subset size (entries).
template <class Work>
std::size_t draw_scoring_subset(Work& work, const Blocks& src, double src_weight, std::size_t m, RandomStream& rng) {
  const std::size_t n = src.total, nb = src.count.size();
  std::size_t size = std::min(n, m);
  if (work.scoring.size() < size) work.scoring.resize(size);
  work.scoring_weight.resize(size);
  work.scoring_index.resize(size);
  if (n <= m) {
    // Weights capped alike: at kMaxScoringEntryWeight times the mean weight.
    const double cap = kMaxScoringEntryWeight * src_weight / static_cast<double>(n);
    std::size_t j = 0;
    for (std::size_t b = 0; b < nb; ++b)
      for (std::size_t i = b * kBlock; i < b * kBlock + src.count[b]; ++i, ++j) {
        work.scoring_index[j] = i;
        work.scoring_weight[j] = std::min(src.weight(i), cap);
      }
  } else {
    // One merge-like walk over the blocks (whole blocks skipped by their count or weight); the
    // targets are ascending by construction.
    std::size_t b = 0;
    while (src.count[b] == 0) ++b;  // n > m > 0: some block holds samples
    if (src.w.empty()) {
      std::size_t base = 0;  // rank of block b's first sample
      for (std::size_t j = 0; j < m; ++j) {
        const double u = (static_cast<double>(j) + rng.uniform()) / static_cast<double>(m);
        const std::size_t target = std::min(n - 1, static_cast<std::size_t>(u * static_cast<double>(n)));
        while (base + src.count[b] <= target) base += src.count[b++];
        work.scoring_index[j] = b * kBlock + (target - base);
        work.scoring_weight[j] = 1.0;
      }
    } else {
      double base = 0;             // weight of the blocks before b
      std::size_t i = b * kBlock;  // current sample: base + prefix[i] is the weight up to it
      const double* prefix = src.prefix.data();
      for (std::size_t j = 0; j < m; ++j) {
        const double t = (static_cast<double>(j) + rng.uniform()) / static_cast<double>(m) * src_weight;
        while (base + src.block_weight[b] <= t) {
          std::size_t next = b + 1;
          while (next < nb && src.count[next] == 0) ++next;
          if (next == nb) break;  // rounding at the very end: stay in the last block
          base += src.block_weight[b];
          b = next;
          i = b * kBlock;
        }
        // The first i with base + prefix[i] > t (or the block's last). base + prefix is nondecreasing,
        // so of 8 compares the true ones come first: their count is how far to move.
        const std::size_t end = b * kBlock + src.count[b];
#if defined(__AVX512F__)
        const __m512d vbase = _mm512_set1_pd(base), vt = _mm512_set1_pd(t);
        // The step is 8 unless this is the last group: the next load does not wait for this compare.
        while (i + 8 < end) {
          const __mmask8 le = _mm512_cmp_pd_mask(_mm512_add_pd(vbase, _mm512_loadu_pd(prefix + i)), vt, _CMP_LE_OQ);
          if (le != 0xFF) {
            i += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(le)));
            break;
          }
          i += 8;
        }
#endif
        while (base + prefix[i] <= t && i + 1 < end) ++i;
        work.scoring_index[j] = i;
        work.scoring_weight[j] = 1.0;
      }
      // The draws are ascending in i: repeats of a sample are adjacent.
      std::size_t k = 0;
      for (std::size_t j = 0; j < m; ++j) {
        if (k > 0 && work.scoring_index[j] == work.scoring_index[k - 1]) {
          work.scoring_weight[k - 1] = std::min(kMaxScoringEntryWeight, work.scoring_weight[k - 1] + 1.0);
        } else {
          work.scoring_index[k] = work.scoring_index[j];
          work.scoring_weight[k++] = 1.0;
        }
      }
      size = k;
      work.scoring_index.resize(size);
      work.scoring_weight.resize(size);
    }
  }
  auto out = work.scoring.mutable_view();
  for (std::size_t j = 0; j < size; ++j) out.set(j, src.q[work.scoring_index[j]]);
  work.scoring_cumulative.resize(size);
  double c = 0;
  for (std::size_t j = 0; j < size; ++j) work.scoring_cumulative[j] = c += work.scoring_weight[j];
  return size;
}

/// The scoring subset of a round: samples and their weights.
struct ScoringSet {
  QuaternionSpan<double> q;
  std::span<const double> w;
};

/// Refits b on its inliers {log b > tau} in the scoring subset until the inlier set stops changing,
/// at most `passes` times (a pass needs kMinimalSubset inliers and a successful fit, else b stays).
template <class Scratch>
Bingham refine(Bingham b, const ScoringSet& S, double tau, int passes, const FitOptions& fit, Scratch& scratch) {
  const std::size_t m = S.q.size();
  scratch.log_density.resize(m);
  scratch.factor.resize(m);
  scratch.mask.resize(m);
  scratch.previous_mask.assign(m, 2);
  for (int pass = 0; pass < passes; ++pass) {
    bingham_log_density<double>(coefficients_of(b), S.q, scratch.log_density);
    // Plain pointers (no aliasing through the vectors): the loop vectorizes.
    const double* l = scratch.log_density.data();
    const double* w = S.w.data();
    double* f = scratch.factor.data();
    unsigned char* mask = scratch.mask.data();
    const unsigned char* previous = scratch.previous_mask.data();
    unsigned changed = 0;
    for (std::size_t j = 0; j < m; ++j) {
      const bool in = l[j] > tau;
      mask[j] = in;
      f[j] = in ? w[j] : 0.0;
      changed |= static_cast<unsigned>(in != previous[j]);
    }
    if (changed == 0) break;
    Moments in;
    accumulate_moments(S.q, scratch.factor.data(), in);
    // Fewer than kMinimalSubset effective distinct inliers: the refit would be the shape of a heavy
    // entry (a resampled particle's copies), not of the samples around it; stop.
    if (in.effective_count() < static_cast<double>(kMinimalSubset)) break;
    try {
      b = fit_bingham(in.scatter(), fit);
    } catch (const std::exception&) {
      break;
    }
    std::swap(scratch.mask, scratch.previous_mask);
  }
  return b;
}

/// Glover's floored log-likelihood above tau_s: sum_j w_j max(0, log b(x_j) - tau_s).
template <class Scratch>
double score(const Bingham& b, const ScoringSet& S, double tau_s, Scratch& scratch) {
  const std::size_t m = S.q.size();
  scratch.log_density.resize(m);
  bingham_log_density<double>(coefficients_of(b), S.q, scratch.log_density);
  double sum = 0;
  for (std::size_t j = 0; j < m; ++j) sum += S.w[j] * std::max(0.0, scratch.log_density[j] - tau_s);
  return sum;
}

}  // namespace

void SampleConsensusFitter::fit(QuaternionSpan<double> samples, std::span<const double> weights, std::uint64_t seed,
                                BinghamMixture& out) {
  const auto start = std::chrono::steady_clock::now();
  if (!weights.empty()) work_->input_prefix.resize(samples.size());
  const InputInfo info = validate_input("SampleConsensusFitter::fit", samples, weights, work_->input_blocks,
                                        &work_->input_weight, weights.empty() ? nullptr : work_->input_prefix.data());
  const SampleConsensusOptions& o = options_;
  Workspace& work = *work_;
  summary_ = MixtureFitSummary{};
  summary_.fitter = name();
  summary_.samples = samples.size();

  const double tau = kLogUniform + o.inlier_log_margin;
  const double tau_score = kLogUniform + o.score_log_margin;
  // Candidates are only scored and classify samples: Newton to 1e-6 (20-30% cheaper than 1e-13) is
  // plenty; components get the full o.fit.
  FitOptions candidate_fit = o.fit;
  candidate_fit.tolerance = std::max(o.fit.tolerance, kCandidateFitTolerance);
  const std::size_t n_in = samples.size();
  bool weighted = !weights.empty();

  // The remaining samples in fixed blocks (see Blocks). Samples of weight 0 never matter: they are
  // dropped up front, and exact copies that follow a sample directly (a resampled set: ancestors in
  // ascending order) are one sample of their summed weight — one copy, only when there are any,
  // packed as a zero-free, copy-free input would be.
  Blocks src;
  int current = 0;
  if (info.positive < n_in || info.duplicates > 0) {
    BlockBuffer& packed = work.sets[0];
    packed.reserve(blocks_of(info.positive), true);
    auto out = packed.q.mutable_view();
    std::size_t k = 0;
    for (std::size_t i = 0; i < n_in; ++i) {
      const double w = weighted ? weights[i] : 1.0;
      if (!(w > 0)) continue;
      const Quaternion q = samples[i];
      if (k > 0 && q.w == out.w[k - 1] && q.x == out.x[k - 1] && q.y == out.y[k - 1] && q.z == out.z[k - 1]) {
        packed.weight[k - 1] += w;
      } else {
        out.set(k, q);
        packed.weight[k++] = w;
      }
    }
    weighted = true;
    packed.count.resize(blocks_of(k));  // merged copies: fewer blocks than reserved (no reallocation)
    packed.block_weight.resize(blocks_of(k));
    for (std::size_t b = 0; b < packed.count.size(); ++b) {
      packed.count[b] = std::min(kBlock, k - b * kBlock);
      double sum = 0;
      for (std::size_t i = b * kBlock; i < b * kBlock + packed.count[b]; ++i) packed.prefix[i] = sum += packed.weight[i];
      packed.block_weight[b] = sum;
    }
    src = packed.view(true, k);
    current = 1;
    summary_.distinct_samples = k;
  } else {
    work.input_count.resize(blocks_of(n_in));
    for (std::size_t b = 0; b < work.input_count.size(); ++b) work.input_count[b] = std::min(kBlock, n_in - b * kBlock);
    src = Blocks{samples, weights, work.input_count, work.input_weight,
                 weighted ? std::span<const double>(work.input_prefix) : std::span<const double>(), n_in};
    summary_.distinct_samples = n_in;
  }
  const std::size_t nb = src.count.size();
  double remaining_weight = info.total_weight;

  std::vector<double>& component_weights = work.component_weights;
  std::vector<Bingham>& components = work.components;
  component_weights.clear();
  components.clear();
  work.ensure_slots();
  bool converged = true;
  const std::size_t min_samples = std::max(o.min_inliers, kMinimalSubset);
  double unsupported_weight = 0;  // inliers of rejected, too thinly supported components
  std::optional<Bingham> heaviest_unsupported;
  double heaviest_unsupported_weight = 0;

  for (int round = 0;; ++round) {
    if (static_cast<int>(components.size()) >= o.max_components) {
      converged = false;
      break;
    }
    if (src.total < min_samples || remaining_weight < o.min_weight * info.total_weight) break;
    summary_.iterations = round + 1;
    const std::uint64_t stream0 = static_cast<std::uint64_t>(round) * kStreamsPerRound;

    // 1. Scoring subset; candidates from random (local) subsets of it, scored on all of it.
    RandomStream subset_rng(seed, stream0);
    const std::size_t m = draw_scoring_subset(work, src, remaining_weight, o.scoring_samples, subset_rng);
    const QuaternionSpan<double> S = work.scoring.view().subspan(0, m);
    const ScoringSet scoring{S, std::span<const double>(work.scoring_weight.data(), m)};
    const std::size_t k_near = o.neighborhood == 0 ? 0 : std::min<std::size_t>(o.neighborhood, m - 1);
    work.trials.resize(o.trials_per_round);
    tbb::parallel_for(0, o.trials_per_round, [&](int t) {
      Workspace::Trial& trial = work.trials[t];
      trial.valid = false;
      trial.score = -std::numeric_limits<double>::infinity();
      Workspace::Scratch& scratch = work.local();
      RandomStream rng(seed, stream0 + 1 + static_cast<std::uint64_t>(t));
      const std::size_t seed_j = draw_cumulative(work.scoring_cumulative, rng.uniform() * work.scoring_cumulative.back());
      std::array<std::size_t, 256> chosen;
      std::size_t n_chosen = 0;
      chosen[n_chosen++] = seed_j;
      auto distinct = [&](std::size_t j) {
        for (std::size_t c = 0; c < n_chosen; ++c)
          if (work.scoring_index[chosen[c]] == work.scoring_index[j]) return false;
        return true;
      };
      // At most subset_size samples (all of a small scoring subset), at least kMinimalSubset distinct.
      const std::size_t want = std::min(static_cast<std::size_t>(o.subset_size), m);
      if (k_near > 0) {
        // The k nearest of the seed (sign-free closeness (q . q_seed)^2), then random picks among them.
        const Quaternion a = S[seed_j];
        scratch.closeness.resize(m);
        for (std::size_t j = 0; j < m; ++j) {
          const double d = a.w * S.w[j] + a.x * S.x[j] + a.y * S.y[j] + a.z * S.z[j];
          scratch.closeness[j] = d * d;
        }
        // The k nearest by a bucket select on sin(angle / 2) = sqrt(1 - closeness) (64 buckets):
        // count, find the bucket where the count reaches k, take everything nearer and the nearest
        // of that bucket (closer first, then lower index). Exact; only the edge bucket is sorted.
        constexpr int kBuckets = 64;
        scratch.bucket.resize(m);
        scratch.order.resize(m);
        scratch.edge.resize(m);
        const std::size_t seed_source = work.scoring_index[seed_j];
        {
          // Plain pointer loops (no aliasing through the vectors' sizes): the bucket loop vectorizes;
          // four interleaved histograms keep repeated buckets from waiting on each other's counts.
          const double* c = scratch.closeness.data();
          const std::size_t* source = work.scoring_index.data();
          std::uint8_t* bucket = scratch.bucket.data();
          for (std::size_t j = 0; j < m; ++j) {
            const double d = std::sqrt(std::max(0.0, 1.0 - c[j]));
            const int nearest = std::min(kBuckets - 1, static_cast<int>(d * kBuckets));
            bucket[j] = static_cast<std::uint8_t>(source[j] == seed_source ? kBuckets : nearest);  // the seed itself
          }
        }
        std::array<std::array<std::uint32_t, kBuckets + 1>, 4> counts{};
        for (std::size_t j = 0; j < m; ++j) ++counts[j & 3][scratch.bucket[j]];
        int edge = 0;
        std::size_t below = 0;
        const auto histogram = [&](int b) { return counts[0][b] + counts[1][b] + counts[2][b] + counts[3][b]; };
        while (edge < kBuckets && below + histogram(edge) < k_near) below += histogram(edge++);
        // One branch-free pass: the nearer samples in index order, the edge bucket's aside.
        std::size_t n_below = 0, n_edge = 0;
        {
          const std::uint8_t* bucket = scratch.bucket.data();
          std::uint32_t* order = scratch.order.data();
          std::uint32_t* at_edge = scratch.edge.data();
          for (std::uint32_t j = 0; j < m; ++j) {
            order[n_below] = j;
            n_below += bucket[j] < edge;
            at_edge[n_edge] = j;
            n_edge += bucket[j] == edge;
          }
        }
        scratch.order.resize(n_below);
        if (edge < kBuckets) {
          // The edge bucket's nearest, closer first (ties: lower index): a strict total order, so the
          // result does not depend on the order in which they were collected.
          const auto less = [&](std::uint32_t i, std::uint32_t j) {
            return scratch.closeness[i] > scratch.closeness[j] || (scratch.closeness[i] == scratch.closeness[j] && i < j);
          };
          const auto e = scratch.edge.begin();
          const auto mid = e + static_cast<std::ptrdiff_t>(k_near - below);
          std::partial_sort(e, mid, e + static_cast<std::ptrdiff_t>(n_edge), less);
          scratch.order.insert(scratch.order.end(), e, mid);
        }
        const std::size_t k = scratch.order.size();
        // Partial Fisher-Yates over the k nearest, skipping repeats of a drawn sample.
        for (std::size_t p = 0; p < k && n_chosen < want; ++p) {
          const std::size_t r = p + std::min(k - p - 1, static_cast<std::size_t>(rng.uniform() * static_cast<double>(k - p)));
          std::swap(scratch.order[p], scratch.order[r]);
          if (distinct(scratch.order[p])) chosen[n_chosen++] = scratch.order[p];
        }
      } else {
        // Glover: distinct samples drawn from the whole remaining set (here: its scoring subset).
        for (int attempt = 0; attempt < 64 * o.subset_size && n_chosen < want; ++attempt) {
          const std::size_t j = draw_cumulative(work.scoring_cumulative, rng.uniform() * work.scoring_cumulative.back());
          if (distinct(j)) chosen[n_chosen++] = j;
        }
      }
      if (n_chosen < kMinimalSubset) return;  // too few distinct samples near the seed
      // The candidate's shape from the positions of its distinct samples, each counted once (the
      // seed was drawn by weight already; weighting again would let a heavy entry alone set it).
      Moments mo;
      for (std::size_t c = 0; c < n_chosen; ++c) {
        const std::size_t j = chosen[c];
        const double f = 1.0, w = S.w[j], x = S.x[j], y = S.y[j], z = S.z[j];
        const double v[10] = {w * w, w * x, w * y, w * z, x * x, x * y, x * z, y * y, y * z, z * z};
        for (int q = 0; q < 10; ++q) mo.s[q] += f * v[q];
        mo.weight += f;
      }
      try {
        trial.candidate = fit_bingham(mo.scatter(), candidate_fit);
      } catch (const std::exception&) {
        return;  // a degenerate subset: no candidate
      }
      trial.candidate = refine(trial.candidate, scoring, tau, o.candidate_refinement_passes, candidate_fit, scratch);
      trial.score = score(trial.candidate, scoring, tau_score, scratch);
      trial.valid = true;
    });
    summary_.candidates += static_cast<std::uint64_t>(o.trials_per_round);

    // 2. The best `finalists` candidates, refined on the scoring subset to their fixed point and
    // rescored; the best of them is the round's candidate (ties: the lower trial index).
    work.finalists.clear();
    for (int t = 0; t < o.trials_per_round; ++t)
      if (work.trials[t].valid) work.finalists.push_back(t);
    if (work.finalists.empty()) break;
    const std::size_t n_final = std::min<std::size_t>(static_cast<std::size_t>(o.finalists), work.finalists.size());
    std::partial_sort(work.finalists.begin(), work.finalists.begin() + static_cast<std::ptrdiff_t>(n_final),
                      work.finalists.end(), [&](int a, int b) {
                        return work.trials[a].score > work.trials[b].score ||
                               (work.trials[a].score == work.trials[b].score && a < b);
                      });
    tbb::parallel_for(std::size_t{0}, n_final, [&](std::size_t f) {
      Workspace::Trial& trial = work.trials[work.finalists[f]];
      Workspace::Scratch& scratch = work.local();
      trial.candidate = refine(trial.candidate, scoring, tau, o.refinement_passes, candidate_fit, scratch);
      trial.score = score(trial.candidate, scoring, tau_score, scratch);
    });
    std::size_t best = 0;
    for (std::size_t f = 1; f < n_final; ++f) {
      const Workspace::Trial &t = work.trials[work.finalists[f]], &b = work.trials[work.finalists[best]];
      if (t.score > b.score || (t.score == b.score && work.finalists[f] < work.finalists[best])) best = f;
    }
    const Bingham refined = work.trials[work.finalists[best]].candidate;

    // 3. Classify every remaining sample: inlier moments for the refit; the outliers go, block by
    // block, to the other buffer (the next round's samples if the component is accepted).
    const QuadraticFormCoefficients<double> coef = coefficients_of(refined);
    BlockBuffer& dst = work.sets[current];
    dst.reserve(nb, weighted);
    work.blocks.assign(nb, {});
    tbb::parallel_for(std::size_t{0}, nb, [&](std::size_t b) {
      const std::size_t begin = b * kBlock, count = src.count[b];
      if (count == 0) return;
      Workspace::Scratch& scratch = work.local();
      scratch.log_density.resize(kBlock);
      scratch.factor.resize(kBlock);
      const QuaternionSpan<double> qb = src.q.subspan(begin, count);
      bingham_log_density<double>(coef, qb, std::span<double>(scratch.log_density.data(), count));
      const double* l = scratch.log_density.data();
      double* f = scratch.factor.data();
      const double threshold = tau;  // a local: stores through f cannot change it, so the loops vectorize
      std::size_t n_in = 0;
      if (weighted) {
        const double* wi = src.w.data() + begin;
        for (std::size_t j = 0; j < count; ++j) {
          f[j] = l[j] > threshold ? wi[j] : 0.0;
          n_in += l[j] > threshold;
        }
      } else {
        for (std::size_t j = 0; j < count; ++j) {
          f[j] = l[j] > threshold ? 1.0 : 0.0;
          n_in += l[j] > threshold;
        }
      }
      // Outliers to the next buffer: a plain copy when the block has no inlier (blocks of other
      // components), nothing when it has no outlier, else a branch-free compaction (every sample
      // is written to the next outlier slot k <= begin + j, which advances only past outliers).
      double* ow = dst.q.w().data();
      double* ox = dst.q.x().data();
      double* oy = dst.q.y().data();
      double* oz = dst.q.z().data();
      double* wo = weighted ? dst.weight.data() : nullptr;
      double* po = weighted ? dst.prefix.data() : nullptr;
      const double* wi = weighted ? src.w.data() + begin : nullptr;
      std::size_t k = begin;
      double outlier_weight = 0;
      if (n_in == 0) {
        std::copy_n(qb.w.data(), count, ow + begin);
        std::copy_n(qb.x.data(), count, ox + begin);
        std::copy_n(qb.y.data(), count, oy + begin);
        std::copy_n(qb.z.data(), count, oz + begin);
        if (weighted) {
          std::copy_n(wi, count, wo + begin);
          std::copy_n(src.prefix.data() + begin, count, po + begin);  // the same block: the same sums
        }
        k = begin + count;
        outlier_weight = weighted ? src.block_weight[b] : static_cast<double>(count);
      } else if (n_in < count) {
        const double *iw = qb.w.data(), *ix = qb.x.data(), *iy = qb.y.data(), *iz = qb.z.data();
        if (weighted) {
          for (std::size_t j = 0; j < count; ++j) {
            const bool out = !(l[j] > threshold);
            ow[k] = iw[j], ox[k] = ix[j], oy[k] = iy[j], oz[k] = iz[j];
            wo[k] = wi[j];
            // Adds exactly 0 for an inlier (weights are finite): no branch on the classification.
            outlier_weight += wi[j] * static_cast<double>(out);
            po[k] = outlier_weight;  // final once k moves on: the running sum up to this outlier
            k += out;
          }
        } else {
          for (std::size_t j = 0; j < count; ++j) {
            ow[k] = iw[j], ox[k] = ix[j], oy[k] = iy[j], oz[k] = iz[j];
            k += !(l[j] > threshold);
          }
          outlier_weight = static_cast<double>(k - begin);
        }
      }
      dst.count[b] = k - begin;
      dst.block_weight[b] = outlier_weight;
      Workspace::BlockResult& r = work.blocks[b];
      accumulate_moments(qb, scratch.factor.data(), r.inliers);
      r.outlier_weight = outlier_weight;
    });
    Moments inliers;
    double outlier_weight = 0;
    for (const auto& r : work.blocks) {
      inliers.add(r.inliers);
      outlier_weight += r.outlier_weight;
    }

    // Acceptance: enough weight, and denser than uniform (rho by the reference set): else no
    // component is left to find.
    if (inliers.count == 0 || inliers.weight < o.min_weight * info.total_weight) break;
    bingham_log_density<double>(coef, work.reference.view(), work.reference_log_density);
    std::size_t inside = 0;
    for (double l : work.reference_log_density) inside += l > tau;
    const double rho = static_cast<double>(inside) / static_cast<double>(work.reference_log_density.size());
    if (inliers.weight < o.min_contrast * rho * remaining_weight) break;
    // Support: at least min_inliers effective distinct samples. A heavy sample with a few
    // neighbours (one resampled particle copied ~1000 times) is real weight but no shape: its
    // inliers go to the uniform leftovers, and the search goes on (other components may remain).
    const bool supported = inliers.effective_count() >= static_cast<double>(o.min_inliers);
    if (supported) {
      components.push_back(fit_bingham(inliers.scatter(), o.fit));
      component_weights.push_back(inliers.weight);
    } else {
      unsupported_weight += inliers.weight;
      ++summary_.unsupported;
      // Kept in case nothing is supported: a posterior collapsed onto a few particles (a likelihood
      // far narrower than the prior's spread) is information, and uniform would discard all of it.
      // Only with a full-rank scatter (>= 4 distinct samples): one or two points would give K at
      // the clamp, a needle the next SMC prior could never leave.
      if (inliers.count >= kMinimalSubset && (!heaviest_unsupported || inliers.weight > heaviest_unsupported_weight)) {
        heaviest_unsupported = fit_bingham(inliers.scatter(), o.fit);
        heaviest_unsupported_weight = inliers.weight;
      }
    }

    // Remove the inliers: the next round works on the outliers.
    std::size_t outliers = 0;
    for (std::size_t c : dst.count) outliers += c;
    src = dst.view(weighted, outliers);
    current = 1 - current;
    remaining_weight = outlier_weight;
    if (summary_.unsupported >= static_cast<std::size_t>(o.max_components)) {
      converged = false;  // as many rejections as components allowed: stop searching
      break;
    }
  }

  // No supported component at all: the heaviest unsupported one stands in, or, for an input of fewer
  // distinct samples than a component needs (all copies of one particle), the ML fit of the whole
  // input (concentrations at the fit's clamp for one distinct sample). A posterior collapsed onto a
  // few particles (a likelihood far narrower than the prior's spread) is information, which a
  // uniform fit would forget. Both keep at least a min_weight share uniform: it keeps some particles
  // of the next SMC prior everywhere, so that the filter can still move away from a wrong collapse.
  // The stand-in's leftovers (remaining outliers + the other unsupported inliers) are that share
  // when they reach min_weight (the fit is then unchanged, bit for bit); else the stand-in is
  // scaled to 1 - min_weight of the total and the uniform component gets min_weight (after one
  // kappa -3000 view on a uniform 20k-particle prior the leftovers were 0.4-4%, below 1% in 11 of
  // 30 stand-in fits: tests/test_filters.cpp, "SMC leaves a wrong collapse ...").
  double uniform_top_up = 0;  // uniform weight beyond the leftovers, taken from the stand-in
  if (components.empty() && heaviest_unsupported) {
    components.push_back(*heaviest_unsupported);
    unsupported_weight -= heaviest_unsupported_weight;
    --summary_.unsupported;
    const double leftovers = (src.total > 0 ? remaining_weight : 0.0) + unsupported_weight;
    const double uniform_floor = o.min_weight * info.total_weight;
    if (leftovers >= uniform_floor) {
      component_weights.push_back(heaviest_unsupported_weight);
    } else {
      component_weights.push_back((1 - o.min_weight) * info.total_weight);
      uniform_top_up = uniform_floor - leftovers;
    }
  } else if (components.empty() && summary_.distinct_samples > 0 && summary_.distinct_samples < min_samples) {
    components.push_back(fit_bingham(samples, weights, o.fit));
    component_weights.push_back((1 - o.min_weight) * remaining_weight);
    remaining_weight *= o.min_weight;
  }
  summary_.converged = converged;
  summary_.components = components.size();
  summary_.unsupported_weight = unsupported_weight / info.total_weight;
  // Leftovers and unsupported inliers (and the stand-in's top-up): a uniform component of their weight share.
  const double leftover = (src.total > 0 ? remaining_weight : 0.0) + unsupported_weight + uniform_top_up;
  if (leftover > 0) {
    component_weights.push_back(leftover);
    components.push_back(Bingham::uniform());
  }
  out.assign_unnormalized(component_weights, components);
  for (std::size_t i = 0; i < out.size(); ++i)
    if (is_uniform(out.component(i))) summary_.uniform_weight += out.weight(i);
  summary_.seconds = seconds_since(start);
}

// =============================================================================================
// EM

struct EmFitter::Workspace {
  struct Scratch {
    AlignedVector<double> buffer;  // components x kBlock log-densities, then responsibilities
    AlignedVector<double> weight;  // kBlock sample weights, zero-padded
    std::vector<unsigned char> reached;  // per component: some r_c of the block is nonzero
  };
  tbb::enumerable_thread_specific<Scratch> scratch;
  std::vector<double> block_sums;  // per block: components x 11 moments, uniform share, log-likelihood
  QuaternionArray<double> subsample;
  std::vector<double> subsample_weight, distance;
  std::vector<InputBlock> input_blocks;
};

EmFitter::EmFitter(const EmOptions& options) : options_(options), work_(std::make_unique<Workspace>()) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
  if (options_.initialization == EmInitialization::sample_consensus)
    consensus_ = std::make_unique<SampleConsensusFitter>(options_.consensus);
}

void EmFitter::reserve(std::size_t max_samples, bool weighted) {
  if (consensus_) consensus_->reserve(max_samples, weighted);
  const std::size_t m = std::min(max_samples, options_.init_samples);
  if (options_.initialization == EmInitialization::kmeans_plus_plus && work_->subsample.size() < m)
    work_->subsample.resize(m);
}

EmFitter::~EmFitter() = default;
EmFitter::EmFitter(EmFitter&&) noexcept = default;
EmFitter& EmFitter::operator=(EmFitter&&) noexcept = default;

namespace {

/// k-means++ seeding (Arthur & Vassilvitskii 2007) on a stratified subsample with the sign-free
/// distance d(q, c) = 1 - (q . c)^2 = sin^2 of half the rotation angle between q and c, which plays
/// the role of the squared distance: each new centre is drawn with probability proportional to
/// w_j min_c d(q_j, c). One hard assignment to the nearest centre, then an ML fit per cluster.
template <class Work>
BinghamMixture kmeans_plus_plus(Work& work, const Source& src, double total_weight, const EmOptions& o,
                                std::uint64_t seed, int restart) {
  const std::size_t n = src.size();
  RandomStream rng(seed, kEmStreamBase + static_cast<std::uint64_t>(restart));
  // Subsample: all samples if few, else stratified draws proportional to weight.
  const std::size_t m = std::min(n, o.init_samples);
  if (work.subsample.size() < m) work.subsample.resize(m);
  work.subsample_weight.resize(m);
  auto sub = work.subsample.mutable_view();
  if (n <= o.init_samples) {
    for (std::size_t i = 0; i < n; ++i) {
      sub.set(i, src.q[i]);
      work.subsample_weight[i] = src.weight(i);
    }
  } else {
    std::size_t i = 0;
    double cumulative = src.weight(0);
    for (std::size_t j = 0; j < m; ++j) {
      const double t = (static_cast<double>(j) + rng.uniform()) / static_cast<double>(m) * total_weight;
      while (cumulative <= t && i + 1 < n) cumulative += src.weight(++i);
      sub.set(j, src.q[i]);
      work.subsample_weight[j] = 1.0;
    }
  }
  const QuaternionSpan<double> S = work.subsample.view().subspan(0, m);
  auto draw = [&](const std::vector<double>& mass) {
    double total = 0;
    for (double v : mass) total += v;
    if (!(total > 0)) return m;  // nothing left to draw: every sample sits on a centre
    const double t = rng.uniform() * total;
    double c = 0;
    for (std::size_t j = 0; j < m; ++j)
      if ((c += mass[j]) > t) return j;
    return m - 1;
  };
  std::vector<Quaternion> centres;
  std::vector<double> mass(work.subsample_weight);
  work.distance.assign(m, 1.0);
  for (int k = 0; k < o.components; ++k) {
    const std::size_t j = draw(mass);
    if (j == m) break;
    const Quaternion c = S[j];
    centres.push_back(c);
    for (std::size_t i = 0; i < m; ++i) {
      const double d = S[i].dot(c);
      work.distance[i] = std::min(work.distance[i], std::max(0.0, 1.0 - d * d));
      mass[i] = work.subsample_weight[i] * work.distance[i];
    }
  }
  std::vector<Moments> clusters(centres.size());
  for (std::size_t i = 0; i < m; ++i) {
    std::size_t best = 0;
    double best_d = -1;
    for (std::size_t c = 0; c < centres.size(); ++c) {
      const double d = S[i].dot(centres[c]);
      if (d * d > best_d) {
        best_d = d * d;
        best = c;
      }
    }
    const double f = work.subsample_weight[i];
    const Quaternion q = S[i];
    const double v[10] = {q.w * q.w, q.w * q.x, q.w * q.y, q.w * q.z, q.x * q.x,
                          q.x * q.y, q.x * q.z, q.y * q.y, q.y * q.z, q.z * q.z};
    for (int k = 0; k < 10; ++k) clusters[best].s[k] += f * v[k];
    clusters[best].weight += f;
    clusters[best].count += f > 0;
  }
  std::vector<double> weights;
  std::vector<Bingham> components;
  for (const Moments& c : clusters) {
    if (!(c.weight > 0)) continue;
    components.push_back(fit_bingham(c.scatter(), o.fit));
    weights.push_back(c.weight);
  }
  if (o.uniform_component) {
    double sum = 0;
    for (double w : weights) sum += w;
    for (double& w : weights) w *= (1 - o.initial_uniform_weight) / sum;
    weights.push_back(o.initial_uniform_weight);
    components.push_back(Bingham::uniform());
  }
  return BinghamMixture::from_unnormalized(std::move(weights), std::move(components));
}

}  // namespace

void EmFitter::fit(QuaternionSpan<double> samples, std::span<const double> weights, std::uint64_t seed,
                   BinghamMixture& out) {
  const auto start = std::chrono::steady_clock::now();
  const InputInfo info = validate_input("EmFitter::fit", samples, weights, work_->input_blocks);
  BinghamMixture initial;
  std::uint64_t candidates = 0;
  if (options_.initialization == EmInitialization::sample_consensus) {
    initial = consensus_->fit(samples, weights, seed);
    candidates = consensus_->summary().candidates;
    out = run(initial, samples, weights, info.total_weight);
  } else {
    // Restarts: keep the run of the highest final log-likelihood (its summary too).
    MixtureFitSummary best_summary;
    for (int r = 0; r < options_.restarts; ++r) {
      initial = kmeans_plus_plus(*work_, Source{samples, weights}, info.total_weight, options_, seed, r);
      BinghamMixture candidate = run(initial, samples, weights, info.total_weight);
      if (r == 0 || summary_.log_likelihood > best_summary.log_likelihood) {
        out = std::move(candidate);
        best_summary = summary_;
      }
    }
    summary_ = best_summary;
  }
  summary_.candidates = candidates;
  summary_.seconds = seconds_since(start);
}

BinghamMixture EmFitter::fit_from(const BinghamMixture& start_mixture, QuaternionSpan<double> samples,
                                  std::span<const double> weights) {
  const auto start = std::chrono::steady_clock::now();
  const InputInfo info = validate_input("EmFitter::fit_from", samples, weights, work_->input_blocks);
  if (start_mixture.empty()) throw std::invalid_argument("bmm::EmFitter::fit_from: the starting mixture is empty");
  BinghamMixture result = run(start_mixture, samples, weights, info.total_weight);
  summary_.seconds = seconds_since(start);
  return result;
}

BinghamMixture EmFitter::run(const BinghamMixture& initial, QuaternionSpan<double> samples,
                             std::span<const double> weights, double total_weight) {
  const EmOptions& o = options_;
  Workspace& work = *work_;
  summary_ = MixtureFitSummary{};
  summary_.fitter = name();
  summary_.samples = samples.size();

  // Starting parameters: Bingham components and the uniform weight.
  std::vector<Bingham> comps;
  std::vector<double> alpha;
  double alpha_u = 0;
  for (std::size_t i = 0; i < initial.size(); ++i) {
    if (is_uniform(initial.component(i))) {
      alpha_u += initial.weight(i);
    } else if (initial.weight(i) > 0) {
      comps.push_back(initial.component(i));
      alpha.push_back(initial.weight(i));
    }
  }
  bool has_uniform = o.uniform_component;
  if (comps.empty()) {
    if (has_uniform) {  // nothing but the uniform: no parameter to estimate
      summary_.uniform_weight = 1;
      summary_.converged = true;
      return BinghamMixture(Bingham::uniform());
    }
    comps.push_back(fit_bingham(samples, weights, o.fit));  // the one-component ML fit
    alpha.assign(1, 1.0);
  }
  {
    double sum = 0;
    for (double a : alpha) sum += a;
    alpha_u = has_uniform ? std::max(alpha_u, o.initial_uniform_weight) : 0.0;
    for (double& a : alpha) a *= (1 - alpha_u) / sum;
  }

  const Source src{samples, weights};
  const std::size_t n = samples.size(), nb = blocks_of(n);
  double previous_ll = -std::numeric_limits<double>::infinity();
  std::vector<QuadraticFormCoefficients<double>> coef;
  for (int it = 0; it < o.max_iterations; ++it) {
    const std::size_t K = comps.size();
    const std::size_t stride = 11 * K + 2;
    coef.clear();
    for (std::size_t c = 0; c < K; ++c) coef.push_back(coefficients_of(comps[c], std::log(alpha[c])));
    const double log_u = has_uniform ? std::log(alpha_u) + kLogUniform : -std::numeric_limits<double>::infinity();
    work.block_sums.assign(nb * stride, 0.0);

    // E-step fused with the M-step's sums, block by block.
    tbb::parallel_for(std::size_t{0}, nb, [&](std::size_t b) {
      const std::size_t begin = b * kBlock, count = std::min(kBlock, n - begin);
      const std::size_t padded = (count + kWidth - 1) / kWidth * kWidth;
      Workspace::Scratch& s = work.scratch.local();
      if (s.buffer.size() < K * kBlock) s.buffer.resize(K * kBlock);
      if (s.weight.size() < kBlock) s.weight.resize(kBlock);
      const QuaternionSpan<double> qb = src.q.subspan(begin, count);
      for (std::size_t c = 0; c < K; ++c) {
        double* l = s.buffer.data() + c * kBlock;
        bingham_log_density<double>(coef[c], qb, std::span<double>(l, count));
        std::fill(l + count, l + padded, 0.0);
      }
      for (std::size_t j = 0; j < count; ++j) s.weight[j] = src.weight(begin + j);
      std::fill(s.weight.begin() + static_cast<std::ptrdiff_t>(count),
                s.weight.begin() + static_cast<std::ptrdiff_t>(padded), 0.0);
      // Per lane: m = max_c e_c, p_c = exp(e_c - m), L = m + log sum p, r_c = w p_c / sum p.
      // A register whose e_c - m are all below -kExpCutoff gets p_c = 0 without the exp: the terms
      // would be < e^-50 = 2e-22, lost when added to sum p >= 1. Well separated components then
      // cost one exp per sample instead of one per component, and blocks a component does not
      // reach skip its moment sums.
      Batch ll(0.0), ru(0.0);
      const Batch lu(log_u), cutoff(-kExpCutoff);
      s.reached.assign(K, 0);
      for (std::size_t j = 0; j < padded; j += kWidth) {
        Batch m = lu;
        for (std::size_t c = 0; c < K; ++c) m = xsimd::max(m, Batch::load_aligned(s.buffer.data() + c * kBlock + j));
        const Batch pu = has_uniform ? xsimd::exp(lu - m) : Batch(0.0);
        Batch sum = pu;
        for (std::size_t c = 0; c < K; ++c) {
          double* l = s.buffer.data() + c * kBlock + j;
          const Batch d = Batch::load_aligned(l) - m;
          if (xsimd::any(d > cutoff)) {
            const Batch p = xsimd::exp(d);
            p.store_aligned(l);
            sum += p;
            s.reached[c] = 1;
          } else {
            Batch(0.0).store_aligned(l);
          }
        }
        const Batch w = Batch::load_aligned(s.weight.data() + j);
        ll = xsimd::fma(w, m + xsimd::log(sum), ll);
        const Batch scale = w / sum;
        for (std::size_t c = 0; c < K; ++c) {
          double* l = s.buffer.data() + c * kBlock + j;
          (Batch::load_aligned(l) * scale).store_aligned(l);
        }
        ru = xsimd::fma(pu, scale, ru);
      }
      double* out = work.block_sums.data() + b * stride;
      for (std::size_t c = 0; c < K; ++c) {
        if (!s.reached[c]) continue;  // all of this block's r_c are 0: its sums stay 0
        Moments mo;
        accumulate_moments(qb, s.buffer.data() + c * kBlock, mo);
        out[11 * c] = mo.weight;
        std::copy(mo.s.begin(), mo.s.end(), out + 11 * c + 1);
      }
      alignas(64) double lanes[2][kWidth];
      ru.store_aligned(lanes[0]);
      ll.store_aligned(lanes[1]);
      for (std::size_t j = 0; j < kWidth; ++j) {
        out[11 * K] += lanes[0][j];
        out[11 * K + 1] += lanes[1][j];
      }
    });
    std::vector<double> sums(stride, 0.0);
    for (std::size_t b = 0; b < nb; ++b)
      for (std::size_t k = 0; k < stride; ++k) sums[k] += work.block_sums[b * stride + k];
    const double ll = sums[11 * K + 1] / total_weight;
    summary_.iterations = it + 1;
    summary_.log_likelihood = ll;
    if (std::abs(ll - previous_ll) < o.tolerance) {
      summary_.converged = true;
      break;
    }
    previous_ll = ll;

    // M-step: weights, exact ML fits of the responsibility-weighted scatters; drop vanished ones.
    std::vector<Bingham> next;
    std::vector<double> next_alpha;
    for (std::size_t c = 0; c < K; ++c) {
      Moments mo;
      mo.weight = sums[11 * c];
      std::copy(sums.begin() + static_cast<std::ptrdiff_t>(11 * c + 1),
                sums.begin() + static_cast<std::ptrdiff_t>(11 * c + 11), mo.s.begin());
      const double a = mo.weight / total_weight;
      if (!(a >= o.min_weight) || !(mo.weight > 0)) {
        ++summary_.dropped;
        continue;
      }
      next.push_back(fit_bingham(mo.scatter(), o.fit));
      next_alpha.push_back(a);
    }
    double a_u = has_uniform ? sums[11 * K] / total_weight : 0.0;
    if (has_uniform && a_u < o.min_weight) {
      has_uniform = false;
      ++summary_.dropped;
      a_u = 0;
    }
    if (next.empty()) {  // every Bingham vanished: keep the heaviest (a mixture needs one)
      std::size_t best = 0;
      for (std::size_t c = 1; c < K; ++c)
        if (sums[11 * c] > sums[11 * best]) best = c;
      Moments mo;
      mo.weight = sums[11 * best];
      std::copy(sums.begin() + static_cast<std::ptrdiff_t>(11 * best + 1),
                sums.begin() + static_cast<std::ptrdiff_t>(11 * best + 11), mo.s.begin());
      next.push_back(mo.weight > 0 ? fit_bingham(mo.scatter(), o.fit) : comps[best]);
      next_alpha.push_back(std::max(mo.weight / total_weight, std::numeric_limits<double>::min()));
      --summary_.dropped;
    }
    double sum = a_u;
    for (double a : next_alpha) sum += a;
    for (double& a : next_alpha) a /= sum;
    alpha_u = a_u / sum;
    comps = std::move(next);
    alpha = std::move(next_alpha);
  }

  summary_.components = comps.size();
  summary_.uniform_weight = has_uniform ? alpha_u : 0.0;
  if (has_uniform) {
    comps.push_back(Bingham::uniform());
    alpha.push_back(alpha_u);
  }
  return BinghamMixture::from_unnormalized(std::move(alpha), std::move(comps));
}

}  // namespace bmm
