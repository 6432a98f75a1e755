#include "bmm/engine/prior_sampler.hpp"

#include <stdexcept>

namespace bmm {

MixturePriorSampler::MixturePriorSampler(const MixtureSamplingOptions& options) : options_(options) {
  if (const std::string e = options_.validate(); !e.empty()) throw std::invalid_argument(e);
}

void MixturePriorSampler::reserve(std::size_t max_components) { counts_.reserve(max_components); }

void MixturePriorSampler::sample(const BinghamMixture& posterior, std::uint64_t seed, MutableQuaternionSpan<double> out) {
  counts_.resize(posterior.size());  // within the reserved storage: no allocation
  summary_ = bmm::sample(posterior, seed, out, counts_, options_);
}

const char* MixturePriorSampler::name() const {
  return options_.method == SamplingMethod::exact ? "exact" : "metropolis_hastings";
}

std::unique_ptr<PriorSampler> make_prior_sampler(const MixtureSamplingOptions& options) {
  return std::make_unique<MixturePriorSampler>(options);
}

}  // namespace bmm
