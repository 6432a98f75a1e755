#include "bmm/models/mixture_sampling.hpp"

#include "bmm/kernels/random.hpp"
#include "format_number.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <cmath>
#include <stdexcept>

namespace bmm {

SamplingOptions MixtureSamplingOptions::component_options(std::size_t component) const {
  SamplingOptions o;
  o.method = method;
  o.burn_in = burn_in;
  o.thinning = thinning;
  o.block_size = block_size;
  o.first_stream = static_cast<std::uint64_t>(component) << 32;
  return o;
}

std::string MixtureSamplingOptions::validate() const {
  if (const std::string e = component_options(0).validate(); !e.empty()) return "MixtureSamplingOptions: " + e;
  return {};
}

void systematic_counts(std::span<const double> weights, std::size_t n, double u, std::span<std::size_t> counts) {
  if (counts.size() != weights.size())
    throw std::invalid_argument("systematic_counts: " + std::to_string(counts.size()) + " counts for " +
                                std::to_string(weights.size()) + " weights (expected equal sizes)");
  if (weights.empty()) throw std::invalid_argument("systematic_counts: no weights");
  if (!(u > 0 && u < 1))
    throw std::invalid_argument("systematic_counts: u = " + detail::format_number(u) + ", expected 0 < u < 1");
  double sum = 0;
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (!(std::isfinite(weights[i]) && weights[i] >= 0))
      throw std::invalid_argument("systematic_counts: weight " + std::to_string(i) + " = " +
                                  detail::format_number(weights[i]) + ", expected finite and >= 0");
    sum += weights[i];
  }
  if (!(sum > 0 && std::isfinite(sum)))
    throw std::invalid_argument("systematic_counts: the weights sum to " + detail::format_number(sum) +
                                ", expected a positive finite sum");
  // The partial sums are formed in the same order as `sum`, so acc <= sum and the cumulative
  // C_i = n acc / sum is nondecreasing and <= n; ceil(n - u) = n closes the sum exactly.
  const double dn = static_cast<double>(n);
  double acc = 0;
  std::size_t previous = 0;  // ceil(0 - u) = 0
  for (std::size_t i = 0; i < weights.size(); ++i) {
    acc += weights[i];
    const double C = i + 1 == weights.size() ? dn : dn * (acc / sum);
    const auto next = static_cast<std::size_t>(std::ceil(C - u));
    counts[i] = next - previous;
    previous = next;
  }
}

void component_counts(const BinghamMixture& m, std::size_t n, std::uint64_t seed, std::span<std::size_t> counts) {
  if (m.empty()) throw std::logic_error("component_counts: the mixture is empty");
  double u = 0;
  fill_uniform(seed, kAllocationStream, std::span<double>(&u, 1));
  systematic_counts(m.weights(), n, u, counts);
}

std::vector<std::size_t> component_counts(const BinghamMixture& m, std::size_t n, std::uint64_t seed) {
  std::vector<std::size_t> counts(m.size());
  component_counts(m, n, seed, counts);
  return counts;
}

MixtureSamplingSummary sample(const BinghamMixture& m, std::uint64_t seed, MutableQuaternionSpan<double> out,
                              std::span<std::size_t> counts, const MixtureSamplingOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  if (m.empty()) throw std::logic_error("sample: the mixture is empty");
  const std::size_t n = out.w.size();
  if (out.x.size() != n || out.y.size() != n || out.z.size() != n)
    throw std::invalid_argument("sample: the output spans w, x, y, z must have equal lengths (got " +
                                std::to_string(n) + ", " + std::to_string(out.x.size()) + ", " +
                                std::to_string(out.y.size()) + ", " + std::to_string(out.z.size()) + ")");
  if (m.size() > kMaxSampledComponents)
    throw std::invalid_argument("sample: " + std::to_string(m.size()) + " components, at most " +
                                std::to_string(kMaxSampledComponents) + " supported");
  if (counts.size() != m.size())
    throw std::invalid_argument("sample: counts has " + std::to_string(counts.size()) + " entries, expected " +
                                std::to_string(m.size()) + " (one per component)");
  // Block numbers (i << 32) + b must not run into the next component's: at most 2^32 blocks.
  if (n > 0 && (n - 1) / options.block_size >= (std::size_t{1} << 32))
    throw std::invalid_argument("sample: " + std::to_string(n) + " samples in blocks of " +
                                std::to_string(options.block_size) +
                                " could give one component more than 2^32 blocks (raise block_size)");
  component_counts(m, n, seed, counts);

  std::atomic<std::uint64_t> proposals{0}, accepted{0};
  std::atomic<std::size_t> sampled{0};
  // Each range finds its first offset by summing the counts before it (O(components) per range,
  // no buffer), then walks its components in order.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m.size()), [&](const tbb::blocked_range<std::size_t>& r) {
    std::size_t offset = 0;
    for (std::size_t i = 0; i < r.begin(); ++i) offset += counts[i];
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      if (counts[i] > 0) {
        const SamplingSummary s =
            sample(m.component(i), seed, out.subspan(offset, counts[i]), options.component_options(i));
        proposals += s.proposals;  // integer sums: the totals do not depend on the order
        accepted += s.accepted;
        ++sampled;
      }
      offset += counts[i];
    }
  });
  MixtureSamplingSummary summary;
  summary.samples = n;
  summary.components_sampled = sampled;
  summary.proposals = proposals;
  summary.accepted = accepted;
  return summary;
}

QuaternionArray<double> sample(const BinghamMixture& m, std::size_t n, std::uint64_t seed,
                               const MixtureSamplingOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  QuaternionArray<double> samples(n);
  std::vector<std::size_t> counts(m.size());
  sample(m, seed, samples.mutable_view(), counts, options);
  return samples;
}

}  // namespace bmm
