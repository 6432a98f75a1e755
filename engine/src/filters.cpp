#include "bmm/engine/filters.hpp"

#include "bmm/models/mixture_product.hpp"
#include "bmm/models/sampling.hpp"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

#if defined(__AVX512F__) && defined(__AVX512VL__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <array>
#include <chrono>
#include <stdexcept>

namespace bmm {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Independent 64-bit seeds for (base seed, step, stage): splitmix64 of a distinct input each.
std::uint64_t derived_seed(std::uint64_t seed, std::size_t step, int stage) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (4 * static_cast<std::uint64_t>(step) + static_cast<std::uint64_t>(stage) + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

enum Stage { kPrior = 0, kResampling = 1, kFit = 2, kSampling = 3 };

#if defined(__AVX512F__) && defined(__AVX512VL__)
/// For each 8-bit mask, the indices of its set lanes in order, one byte per output lane (the rest
/// 0): the permutation that moves the kept lanes of 8 to the front.
constexpr std::array<std::uint64_t, 256> kept_lanes_table() {
  std::array<std::uint64_t, 256> table{};
  for (unsigned mask = 0; mask < 256; ++mask) {
    unsigned out = 0;
    for (unsigned lane = 0; lane < 8; ++lane)
      if (mask & (1u << lane)) table[mask] |= std::uint64_t{lane} << (8 * out++);
  }
  return table;
}
constexpr std::array<std::uint64_t, 256> kKeptLanes = kept_lanes_table();
#endif

/// The particles i0 .. i1 - 1 with a nonzero copy count, in order, written to out[k0 .. end) with
/// their counts as multiplicities; `scratch` is a slot of this block's own that takes the writes
/// past `end` (no other block writes it).
void compact_copied(const std::uint32_t* counts, QuaternionSpan<double> in, std::size_t i0, std::size_t i1,
                    std::size_t k0, std::size_t end, std::size_t scratch, MutableQuaternionSpan<double> out,
                    double* multiplicity) {
  std::size_t k = k0, i = i0;
#if defined(__AVX512F__) && defined(__AVX512VL__)
  // 8 particles at a time while a full 8-lane store stays within the block's output: each array
  // permuted by the kept lanes' indices (a table look-up) and stored whole; the lanes past the kept
  // ones are overwritten by the next store or the loop below. 14% faster than five compress-stores
  // per 8 in a scratch loop (56.8 vs 65.8 us per 100k, 1 thread), ~25 us of the step's 2-thread
  // resampling stage. (Not _mm512_maskz_compress_epi64 for the indices: GCC 12 at -O1
  // -fsanitize=thread drops its zero-masking and the result is wrong there.)
  for (; i + 8 <= i1 && k + 8 <= end; i += 8) {
    const __m256i n = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(counts + i));
    const __mmask8 keep = _mm256_cmpneq_epu32_mask(n, _mm256_setzero_si256());
    const __m512i index = _mm512_cvtepu8_epi64(_mm_cvtsi64_si128(static_cast<long long>(kKeptLanes[keep])));
    _mm512_storeu_pd(out.w.data() + k, _mm512_permutexvar_pd(index, _mm512_loadu_pd(in.w.data() + i)));
    _mm512_storeu_pd(out.x.data() + k, _mm512_permutexvar_pd(index, _mm512_loadu_pd(in.x.data() + i)));
    _mm512_storeu_pd(out.y.data() + k, _mm512_permutexvar_pd(index, _mm512_loadu_pd(in.y.data() + i)));
    _mm512_storeu_pd(out.z.data() + k, _mm512_permutexvar_pd(index, _mm512_loadu_pd(in.z.data() + i)));
    _mm512_storeu_pd(multiplicity + k, _mm512_permutexvar_pd(index, _mm512_cvtepu32_pd(n)));
    k += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(keep)));
  }
#endif
  // Branch-free: every particle is written to slot k, which advances past ancestors only; once
  // the block's ancestors are all written, k would be the next block's first slot, so the writes
  // go to the scratch slot instead.
  for (; i < i1; ++i) {
    const std::size_t d = k < end ? k : scratch;
    out.w[d] = in.w[i], out.x[d] = in.x[i], out.y[d] = in.y[i], out.z[d] = in.z[i];
    multiplicity[d] = static_cast<double>(counts[i]);
    k += counts[i] > 0;
  }
}

}  // namespace

int arena_threads(int threads) {
  const std::size_t allowed =
      oneapi::tbb::global_control::active_value(oneapi::tbb::global_control::max_allowed_parallelism);
  const int cap = static_cast<int>(std::clamp<std::size_t>(allowed, 1, 1 << 20));
  return threads <= 0 ? cap : std::min(threads, cap);
}

namespace {

/// The host's arena if given, else a new one of `threads` threads owned by `owned`.
oneapi::tbb::task_arena* choose_arena(oneapi::tbb::task_arena* host, int threads,
                                      std::unique_ptr<oneapi::tbb::task_arena>& owned) {
  if (host) return host;
  // (Copied to a prvalue first: TBB declares `automatic` without an out-of-line definition.)
  const int automatic = int{oneapi::tbb::task_arena::automatic};
  owned = std::make_unique<oneapi::tbb::task_arena>(threads == 0 ? automatic : arena_threads(threads));
  return owned.get();
}

std::string check_threads(int threads) {
  if (threads < 0) return "threads = " + std::to_string(threads) + " must be >= 0 (0 = all cores)";
  return {};
}

}  // namespace

std::string SmcOptions::validate() const {
  if (particles < 2) return "SmcOptions: particles = " + std::to_string(particles) + " must be >= 2";
  if (particles > (std::size_t{1} << 31)) return "SmcOptions: particles = " + std::to_string(particles) + " must be <= 2^31";
  if (auto e = check_threads(threads); !e.empty()) return "SmcOptions: " + e;
  if (weighting_precision != Precision::float32 && weighting_precision != Precision::float64)
    return "SmcOptions: weighting_precision must be float32 or float64 (got enum value " +
           std::to_string(static_cast<int>(weighting_precision)) + ")";
  if (auto e = resampling.validate(); !e.empty()) return "SmcOptions.resampling: " + e;
  if (auto e = fit.validate(); !e.empty()) return "SmcOptions.fit: " + e;
  if (auto e = sampling.validate(); !e.empty()) return "SmcOptions.sampling: " + e;
  return {};
}

SmcFilter::SmcFilter(const SmcOptions& options) : options_(options), resampler_(options.resampling) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
  arena_ = choose_arena(options_.arena, options_.threads, owned_arena_);
  fitter_ = make_mixture_fitter(options_.fit);
  const std::size_t m = options_.particles;
  // The compaction of the resampled set works in the resampler's blocks (their distinct ancestors
  // are counted with the copies); its output is in particle order whatever the blocks.
  const std::size_t block = options_.resampling.block_size;
  const std::size_t blocks = (m + block - 1) / block;
  particles_.resize(m);
  ancestors_.resize(m + blocks);  // + one scratch slot per block (the compaction's last write)
  multiplicity_.resize(m + blocks);
  log_weights_.resize(m);
  offspring_.resize(m);
  block_offsets_.resize(blocks + 1);
  resampler_.reserve(m, m);
  posterior_ = BinghamMixture(Bingham::uniform());
  // Every buffer of the step path now (inside the arena, so per-thread scratch has a slot for each
  // of its threads), so steps allocate nothing (tests/test_step_allocations.cpp).
  const std::size_t max_components = max_fitted_components(options_.fit);
  posterior_.reserve(max_components);
  counts_.reserve(max_components);
  counts_.resize(1);
  arena_->execute([&] {
    fitter_->reserve(m, true);  // its buffers now, not as page faults in the first step
    bmm::sample(posterior_, derived_seed(options_.seed, 0, kPrior), particles_.mutable_view(), counts_, options_.sampling);
  });
  summary_.threads_requested = options_.threads;
  summary_.threads_used = arena_->max_concurrency();
}

SmcFilter::~SmcFilter() = default;

const StepSummary& SmcFilter::step(const BinghamMixture& measurement) {
  if (measurement.empty()) throw std::invalid_argument("SmcFilter::step: the measurement mixture is empty");
  const std::size_t t = ++steps_;
  StepSummary s;
  s.step = t;
  s.threads_requested = options_.threads;
  s.threads_used = arena_->max_concurrency();
  const auto t_step = Clock::now();
  arena_->execute([&] {
    auto t0 = Clock::now();
    measurement.log_density(particles_.view(), std::span<double>(log_weights_), options_.weighting_precision);
    s.weighting_seconds = since(t0);

    t0 = Clock::now();
    const std::size_t m = offspring_.size();
    const ResamplingSummary r =
        resampler_.offspring_counts(log_weights_, derived_seed(options_.seed, t, kResampling), 0, m, offspring_);
    s.effective_sample_size = r.effective_sample_size;
    // The resampled set as (distinct ancestor, copy count), in particle order: the resampler
    // counted each block's ancestors; their offsets in block order, then each block writes its own.
    const std::size_t blocks = block_offsets_.size() - 1, block = options_.resampling.block_size;
    const std::span<const std::size_t> per_block = resampler_.distinct_per_block();
    block_offsets_[0] = 0;
    for (std::size_t b = 0; b < blocks; ++b) block_offsets_[b + 1] = block_offsets_[b] + per_block[b];
    const std::size_t distinct = block_offsets_[blocks];
    oneapi::tbb::parallel_for(oneapi::tbb::blocked_range<std::size_t>(0, blocks, 1),
                              [&](const oneapi::tbb::blocked_range<std::size_t>& range) {
                                for (std::size_t b = range.begin(); b != range.end(); ++b)
                                  compact_copied(offspring_.data(), particles_.view(), b * block,
                                                 std::min(m, (b + 1) * block), block_offsets_[b],
                                                 block_offsets_[b + 1], m + b, ancestors_.mutable_view(),
                                                 multiplicity_.data());
                              });
    s.resampling_seconds = since(t0);

    t0 = Clock::now();
    fitter_->fit(ancestors_.view().subspan(0, distinct), std::span<const double>(multiplicity_.data(), distinct),
                 derived_seed(options_.seed, t, kFit), posterior_);
    s.fit_seconds = since(t0);

    t0 = Clock::now();
    counts_.resize(posterior_.size());
    bmm::sample(posterior_, derived_seed(options_.seed, t, kSampling), particles_.mutable_view(), counts_, options_.sampling);
    s.sampling_seconds = since(t0);
  });
  s.components = posterior_.size();
  s.seconds = since(t_step);
  summary_ = s;
  return summary_;
}

std::string MultiplyReduceOptions::validate() const {
  if (n_max < 1) return "MultiplyReduceOptions: n_max must be >= 1";
  if (n_max > kMaxNmax)
    return "MultiplyReduceOptions: n_max = " + std::to_string(n_max) + " must be <= 2^24 (the reduction's n x n tables of "
           "N_max x measurement components would not fit)";
  if (auto e = check_threads(threads); !e.empty()) return "MultiplyReduceOptions: " + e;
  if (auto e = reduction.validate(); !e.empty()) return "MultiplyReduceOptions.reduction: " + e;
  return {};
}

MultiplyReduceFilter::MultiplyReduceFilter(const MultiplyReduceOptions& options) : options_(options) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
  arena_ = choose_arena(options_.arena, options_.threads, owned_arena_);
  reducer_ = make_reducer(options_.reduction);
  MixtureProductOptions po;
  po.weights = options_.exact_product_weights ? MixtureProductWeights::exact : MixtureProductWeights::dropped_integral;
  multiplier_ = MixtureMultiplier(po);
  posterior_ = BinghamMixture(Bingham::uniform());
  posterior_.reserve(options_.n_max);
  summary_.threads_requested = options_.threads;
  summary_.threads_used = arena_->max_concurrency();
}

MultiplyReduceFilter::~MultiplyReduceFilter() = default;

const StepSummary& MultiplyReduceFilter::step(const BinghamMixture& measurement) {
  if (measurement.empty()) throw std::invalid_argument("MultiplyReduceFilter::step: the measurement mixture is empty");
  StepSummary s;
  s.step = ++steps_;
  s.threads_requested = options_.threads;
  s.threads_used = arena_->max_concurrency();
  const auto t_step = Clock::now();
  arena_->execute([&] {
    auto t0 = Clock::now();
    // Storage for the largest product a measurement of this size can give (n_max x M), reserved
    // when a measurement is larger than any before: the first step pays, later ones never allocate.
    const std::size_t largest = std::max(options_.n_max, posterior_.size()) * measurement.size();
    if (largest > reserved_product_) {
      if (largest > MultiplyReduceOptions::kMaxProductComponents)  // n_max <= 2^24: no overflow above
        throw std::invalid_argument("MultiplyReduceOptions: n_max = " + std::to_string(options_.n_max) + " times " +
                                    std::to_string(measurement.size()) +
                                    " measurement components is more than 2^28 product components (the "
                                    "reduction's n x n tables would not fit size_t)");
      multiplier_.reserve(largest);
      product_.reserve(largest);
      reducer_->reserve(largest);
      reserved_product_ = largest;
    }
    multiplier_.multiply(posterior_, measurement, product_);
    s.product_seconds = since(t0);
    s.components_before_reduction = product_.size();
    t0 = Clock::now();
    reducer_->reduce(product_, options_.n_max, posterior_);
    s.reduction_seconds = since(t0);
  });
  s.components = posterior_.size();
  s.seconds = since(t_step);
  summary_ = s;
  return summary_;
}

}  // namespace bmm
