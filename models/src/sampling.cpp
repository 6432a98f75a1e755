// The samplers' options, checks and the forwarding to the SIMD target chosen at run time
// (sampling_simd.cpp), and the isotropic sampler's envelope.
#include "bmm/models/sampling.hpp"

#include "simd_dispatch.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

BMM_SIMD_DECLARE(
  SamplingSummary sample_blocks(const Bingham&, std::uint64_t, const MutableQuaternionSpan<double>&,
                                const SamplingOptions&);
  SamplingSummary sample_isotropic_blocks(const IsotropicEnvelope&, std::uint64_t,
                                          const MutableQuaternionSpan<double>&, const SamplingOptions&);)

namespace bmm {

std::string SamplingOptions::validate() const {
  if (method != SamplingMethod::metropolis_hastings && method != SamplingMethod::exact)
    return "SamplingOptions.method must be metropolis_hastings or exact (got enum value " +
           std::to_string(static_cast<int>(method)) + ")";
  if (burn_in < 0 || burn_in > 1000000)
    return "SamplingOptions.burn_in must be in [0, 1000000] (got " + std::to_string(burn_in) + ")";
  if (thinning < 1 || thinning > 10000)
    return "SamplingOptions.thinning must be in [1, 10000] (got " + std::to_string(thinning) + ")";
  if (block_size < 1) return "SamplingOptions.block_size must be >= 1 (got 0)";
  if (first_stream >= kSamplingBlockLimit)
    return "SamplingOptions.first_stream must be < 2^60 (got " + std::to_string(first_stream) + ")";
  return {};
}

namespace {

// The checks of every sampling call (std::invalid_argument naming the problem).
void check_sampling_call(const MutableQuaternionSpan<double>& out, const SamplingOptions& options) {
  if (const std::string error = options.validate(); !error.empty())
    throw std::invalid_argument(error);
  if (out.x.size() != out.w.size() || out.y.size() != out.w.size() ||
      out.z.size() != out.w.size())
    throw std::invalid_argument("sample: the output spans w, x, y, z must have equal lengths (got " +
                                std::to_string(out.w.size()) + ", " + std::to_string(out.x.size()) +
                                ", " + std::to_string(out.y.size()) + ", " +
                                std::to_string(out.z.size()) + ")");
  const std::size_t n_blocks = out.size() == 0 ? 0 : (out.size() - 1) / options.block_size + 1;
  if (n_blocks > kSamplingBlockLimit - options.first_stream)
    throw std::invalid_argument("sample: blocks first_stream + b = " + std::to_string(options.first_stream) +
                                " + [0, " + std::to_string(n_blocks) +
                                ") exceed 2^60, the block numbers with distinct PCG streams");
}

// The envelope of the isotropic sampler (its pieces and their masses: sampling_simd.cpp, above
// isotropic_block).
IsotropicEnvelope isotropic_envelope(const Bingham& b) {
  IsotropicEnvelope s;
  for (int i = 0; i < 4; ++i) s.mode[static_cast<std::size_t>(i)] = b.mode()[i];
  s.lambda = -b.kappa()[0];
  const double mass_gamma = std::sqrt(std::numbers::pi) / 2 * std::pow(s.lambda, -1.5);  // Gamma(3/2) lambda^-3/2
  const double mass_uniform = std::numbers::pi / 2;                                      // B(3/2, 1/2)
  // The envelope's mass f(s0) = mass_gamma (1 - s0)^-1/2 + mass_uniform e^{-lambda s0} is convex in
  // s0; its minimum solves e^{-lambda s0} = mass_gamma (1 - s0)^-3/2 / (2 lambda mass_uniform). For
  // large lambda, s0 ~ log(lambda) / lambda and the fixed-point iteration below converges in a few
  // steps; otherwise the derivative's root is bisected on [0, 0.99].
  const auto slope = [&](double x) {
    return 0.5 * mass_gamma * std::pow(1 - x, -1.5) - s.lambda * mass_uniform * std::exp(-s.lambda * x);
  };
  double s0 = 0;
  if (slope(0) < 0) {
    if (s.lambda >= 50) {
      for (int i = 0; i < 20; ++i) {
        const double next = std::log(2 * s.lambda * mass_uniform * std::pow(1 - s0, 1.5) / mass_gamma) / s.lambda;
        if (next == s0) break;
        s0 = next;
      }
    } else {
      double lo = 0, hi = 0.99;
      if (slope(hi) < 0) lo = hi;
      for (int i = 0; i < 40 && lo < hi; ++i) (slope(0.5 * (lo + hi)) < 0 ? lo : hi) = 0.5 * (lo + hi);
      s0 = lo;
    }
  }
  const double m = 1 / std::sqrt(1 - s0);
  const double mass_a = m * mass_gamma, mass_b = std::exp(-s.lambda * s0) * mass_uniform;
  if (mass_a + mass_b < mass_uniform) {
    s.s0 = s0;
    s.gamma_share = mass_a / (mass_a + mass_b);
  } else {
    // The uniform piece alone (s0 = 0 covers all of t; accepted with e^{-lambda s}) has less mass.
    s.s0 = 0;
    s.gamma_share = 0;
  }
  return s;
}

}  // namespace



SamplingSummary sample(const Bingham& b, std::uint64_t seed, MutableQuaternionSpan<double> out,
                       const SamplingOptions& options) {
  check_sampling_call(out, options);
  BMM_SIMD_DISPATCH(sample_blocks(b, seed, out, options))
}

bool is_isotropic(const Bingham& b) { return b.kappa()[0] == b.kappa()[2] && b.kappa()[0] < 0; }

IsotropicSampler::IsotropicSampler(const Bingham& b) {
  if (!is_isotropic(b))
    throw std::invalid_argument("sample_isotropic: K = (" + std::to_string(b.kappa()[0]) + ", " +
                                std::to_string(b.kappa()[1]) + ", " + std::to_string(b.kappa()[2]) +
                                ") is not isotropic (expected k1 = k2 = k3 < 0)");
  envelope_ = isotropic_envelope(b);
}

SamplingSummary IsotropicSampler::sample(std::uint64_t seed, MutableQuaternionSpan<double> out,
                                         const SamplingOptions& options) const {
  check_sampling_call(out, options);
  SamplingOptions o = options;
  o.method = SamplingMethod::exact;
  BMM_SIMD_DISPATCH(sample_isotropic_blocks(envelope_, seed, out, o))
}

SamplingSummary sample_isotropic(const Bingham& b, std::uint64_t seed, MutableQuaternionSpan<double> out,
                                 const SamplingOptions& options) {
  return IsotropicSampler(b).sample(seed, out, options);
}

QuaternionArray<double> sample(const Bingham& b, std::size_t n, std::uint64_t seed,
                               const SamplingOptions& options) {
  if (const std::string error = options.validate(); !error.empty())
    throw std::invalid_argument(error);
  if (n > std::vector<double>().max_size())
    throw std::invalid_argument("sample: n = " + std::to_string(n) + " is too many (its buffers would not fit size_t)");
  QuaternionArray<double> samples(n);
  sample(b, seed, samples.mutable_view(), options);
  return samples;
}

}  // namespace bmm
