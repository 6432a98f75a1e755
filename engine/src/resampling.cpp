// The resampler's options, its scratch and the forwarding of its draws to the SIMD target chosen at
// run time (resampling_simd.cpp); the effective sample size and the checks of the log-weights.
#include "bmm/engine/resampling.hpp"

#include "simd_dispatch.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

BMM_SIMD_DECLARE(struct Tag;)

namespace bmm {

#define BMM_RESAMPLER_SPECIALIZATIONS(ns)                                                                        \
  template <>                                                                                                  \
  ResamplingSummary Resampler::resample_on<ns::Tag>(std::span<const double>, std::uint64_t, std::uint64_t,    \
                                                    std::span<std::uint32_t>);                                 \
  template <>                                                                                                  \
  ResamplingSummary Resampler::offspring_counts_on<ns::Tag>(std::span<const double>, std::uint64_t,           \
                                                            std::uint64_t, std::size_t, std::span<std::uint32_t>);
BMM_SIMD_FOR_EACH_NS(BMM_RESAMPLER_SPECIALIZATIONS)
#undef BMM_RESAMPLER_SPECIALIZATIONS

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::size_t block_count(std::size_t n, std::size_t block) { return (n + block - 1) / block; }

}  // namespace

const char* to_string(ResamplingScheme scheme) {
  switch (scheme) {
    case ResamplingScheme::systematic: return "systematic";
    case ResamplingScheme::multinomial: return "multinomial";
    case ResamplingScheme::stratified: return "stratified";
    case ResamplingScheme::residual: return "residual";
  }
  return "unknown";
}

std::string ResamplingOptions::validate() const {
  switch (scheme) {
    case ResamplingScheme::systematic:
    case ResamplingScheme::multinomial:
    case ResamplingScheme::stratified:
    case ResamplingScheme::residual: break;
    default:
      return "ResamplingOptions.scheme must be systematic, multinomial, stratified or residual (got enum value " +
             std::to_string(static_cast<int>(scheme)) + ")";
  }
  if (block_size < 64 || block_size > (std::size_t{1} << 24))
    return "ResamplingOptions.block_size must be in [64, 2^24] (got " + std::to_string(block_size) + ")";
  return {};
}

Resampler::Resampler(const ResamplingOptions& options) : options_(options) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
}

void Resampler::reserve(std::size_t particles, std::size_t offspring) {
  // Sized, not only reserved: the pages are written now rather than faulted in by the first call
  // (the calls resize within these sizes, which allocates and touches nothing new).
  const auto presize = [](auto& v, std::size_t k) {
    if (v.size() < k) v.resize(k);
  };
  const std::size_t block = options_.block_size;
  presize(cumulative_, particles);
  presize(blocks_, block_count(particles, block));
  presize(distinct_, block_count(particles, block));
  if (options_.scheme == ResamplingScheme::residual) {
    presize(weights_, particles);
    presize(counts_, particles);
  }
  if (options_.scheme != ResamplingScheme::systematic) {
    presize(positions_, offspring + 2);
    presize(block_sums_, block_count(offspring, block) + 1);
  }
  if (options_.scheme == ResamplingScheme::multinomial || options_.scheme == ResamplingScheme::residual)
    presize(ancestors_, offspring);
}

// The global max (the error for a NaN or +inf, or for no finite log-weight), each block's scale
// exp(block max - max) and offset, and the effective sample size. Returns the global max.
double Resampler::combine_blocks(std::span<const double> log_weights, ResamplingSummary& summary) {
  const std::size_t n = log_weights.size();
  const double* l = log_weights.data();
  double top = -kInf;
  bool bad = false;
  for (const BlockStats& s : blocks_) {
    top = std::max(top, s.max);
    bad = bad || s.bad;
    summary.zero_weight += s.zero;
  }
  if (bad) {
    for (std::size_t i = 0; i < n; ++i)
      if (std::isnan(l[i]) || l[i] == kInf)
        throw std::invalid_argument("resample: log-weight " + std::to_string(i) + " is " +
                                    (std::isnan(l[i]) ? "NaN" : "+inf") + "; expected a finite value or -inf");
  }
  if (top == -kInf)
    throw std::invalid_argument("resample: every one of the " + std::to_string(n) +
                                " log-weights is -inf; expected at least one finite");

  double running = 0, squares = 0;
  for (BlockStats& s : blocks_) {
    s.scale = s.max == -kInf ? 0.0 : std::exp(s.max - top);
    s.offset = running;
    running += s.scale * s.total;
    squares += (s.scale * s.scale) * s.squares;
  }
  summary.effective_sample_size = running * running / squares;
  return top;
}

ResamplingSummary Resampler::resample(std::span<const double> log_weights, std::uint64_t seed, std::uint64_t stream,
                                      std::span<std::uint32_t> ancestors) {
  BMM_SIMD_DISPATCH_TAGGED(resample_on, log_weights, seed, stream, ancestors)
}

ResamplingSummary Resampler::offspring_counts(std::span<const double> log_weights, std::uint64_t seed,
                                              std::uint64_t stream, std::size_t offspring,
                                              std::span<std::uint32_t> counts) {
  BMM_SIMD_DISPATCH_TAGGED(offspring_counts_on, log_weights, seed, stream, offspring, counts)
}

ResamplingSummary resample(std::span<const double> log_weights, std::uint64_t seed, std::uint64_t stream,
                           std::span<std::uint32_t> ancestors, const ResamplingOptions& options) {
  Resampler resampler(options);
  return resampler.resample(log_weights, seed, stream, ancestors);
}

}  // namespace bmm
