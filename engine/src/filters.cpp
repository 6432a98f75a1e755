#include "bmm/engine/filters.hpp"

#include "bmm/models/mixture_product.hpp"
#include "bmm/models/sampling.hpp"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

#if defined(__AVX512F__) && defined(__AVX512VL__)
#include <immintrin.h>
#endif

#include <algorithm>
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

/// Particles per block of the compaction of the resampled set (fixed: the output order, hence
/// the fit, never depends on the thread count).
constexpr std::size_t kCompactionBlock = 4096;

/// The host's arena if given, else a new one of `threads` threads owned by `owned`.
oneapi::tbb::task_arena* choose_arena(oneapi::tbb::task_arena* host, int threads,
                                      std::unique_ptr<oneapi::tbb::task_arena>& owned) {
  if (host) return host;
  // (Copied to a prvalue first: TBB declares `automatic` without an out-of-line definition.)
  const int automatic = int{oneapi::tbb::task_arena::automatic};
  owned = std::make_unique<oneapi::tbb::task_arena>(threads == 0 ? automatic : threads);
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
  const std::size_t blocks = (m + kCompactionBlock - 1) / kCompactionBlock;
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
    // The resampled set as (distinct ancestor, copy count), in particle order: per fixed block the
    // number of ancestors, their offsets in block order, then each block writes its own.
    const std::size_t blocks = block_offsets_.size() - 1;
    const auto for_blocks = [&](auto&& body) {
      oneapi::tbb::parallel_for(oneapi::tbb::blocked_range<std::size_t>(0, blocks, 1),
                                [&](const oneapi::tbb::blocked_range<std::size_t>& r) {
                                  for (std::size_t b = r.begin(); b != r.end(); ++b)
                                    body(b, b * kCompactionBlock, std::min(m, (b + 1) * kCompactionBlock));
                                });
    };
    for_blocks([&](std::size_t b, std::size_t i0, std::size_t i1) {
      std::size_t k = 0;
      for (std::size_t i = i0; i < i1; ++i) k += offspring_[i] > 0;  // branch-free: vectorizes
      block_offsets_[b + 1] = k;
    });
    block_offsets_[0] = 0;
    for (std::size_t b = 0; b < blocks; ++b) block_offsets_[b + 1] += block_offsets_[b];
    const std::size_t distinct = block_offsets_[blocks];
    {
      const MutableQuaternionSpan<double> out = ancestors_.mutable_view();
      const QuaternionSpan<double> in = particles_.view();
      for_blocks([&](std::size_t b, std::size_t i0, std::size_t i1) {
        std::size_t k = block_offsets_[b];
        std::size_t i = i0;
#if defined(__AVX512F__) && defined(__AVX512VL__)
        // 8 particles at a time: the ancestors' lanes compress-stored (only they are written).
        const std::uint32_t* c = offspring_.data();
        for (; i + 8 <= i1; i += 8) {
          const __m256i n = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(c + i));
          const __mmask8 keep = _mm256_cmpneq_epu32_mask(n, _mm256_setzero_si256());
          _mm512_mask_compressstoreu_pd(out.w.data() + k, keep, _mm512_loadu_pd(in.w.data() + i));
          _mm512_mask_compressstoreu_pd(out.x.data() + k, keep, _mm512_loadu_pd(in.x.data() + i));
          _mm512_mask_compressstoreu_pd(out.y.data() + k, keep, _mm512_loadu_pd(in.y.data() + i));
          _mm512_mask_compressstoreu_pd(out.z.data() + k, keep, _mm512_loadu_pd(in.z.data() + i));
          _mm512_mask_compressstoreu_pd(multiplicity_.data() + k, keep, _mm512_cvtepu32_pd(n));
          k += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(keep)));
        }
#endif
        // Branch-free: every particle is written to slot k, which advances past ancestors only;
        // once the block's ancestors are all written, k would be the next block's first slot, so
        // the writes go to this block's scratch slot m + b instead.
        const std::size_t end = block_offsets_[b + 1], scratch = m + b;
        for (; i < i1; ++i) {
          const std::size_t d = k < end ? k : scratch;
          out.w[d] = in.w[i], out.x[d] = in.x[i], out.y[d] = in.y[i], out.z[d] = in.z[i];
          multiplicity_[d] = static_cast<double>(offspring_[i]);
          k += offspring_[i] > 0;
        }
      });
    }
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
