// The EM fitter (bmm/engine/mixture_fit.hpp): its initialization (the sample consensus, or
// k-means++ in kmeans_plus_plus.cpp), then E-steps fused with the M-step's sums, block by block, and
// M-steps of exact ML fits, until the mean log-likelihood settles.
#include "bmm/engine/mixture_fit.hpp"

#include "em.hpp"
#include "simd_dispatch.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <span>
#include <stdexcept>
#include <utility>
#include <vector>

BMM_SIMD_DECLARE(void em_e_step_block(fit_impl::EmWorkspace&, const fit_impl::Source&, std::size_t, std::size_t,
                                      const std::vector<QuadraticFormCoefficients<double>>&, double, bool,
                                      std::size_t);)

namespace bmm {

struct EmFitter::Workspace : fit_impl::EmWorkspace {};

using namespace fit_impl;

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

namespace fit_impl {
namespace {

/// EM's parameters: the Bingham components, their weights, the uniform component's weight.
struct EmParameters {
  std::vector<Bingham> comps;
  std::vector<double> alpha;
  double alpha_u = 0;
  bool has_uniform = false;
};

/// The starting parameters from `initial` (weights rescaled to 1 - alpha_u); false when `initial`
/// has no Bingham component and EM a uniform one: nothing to estimate.
bool start_parameters(const BinghamMixture& initial, QuaternionSpan<double> samples, std::span<const double> weights,
                      const EmOptions& o, EmParameters& p) {
  // Starting parameters: Bingham components and the uniform weight.
  std::vector<Bingham>& comps = p.comps;
  std::vector<double>& alpha = p.alpha;
  double& alpha_u = p.alpha_u;
  bool& has_uniform = p.has_uniform;
  for (std::size_t i = 0; i < initial.size(); ++i) {
    if (initial.component(i).is_uniform()) {
      alpha_u += initial.weight(i);
    } else if (initial.weight(i) > 0) {
      comps.push_back(initial.component(i));
      alpha.push_back(initial.weight(i));
    }
  }
  has_uniform = o.uniform_component;
  if (comps.empty()) {
    if (has_uniform) return false;  // nothing but the uniform: no parameter to estimate
    comps.push_back(fit_bingham(samples, weights, o.fit));  // the one-component ML fit
    alpha.assign(1, 1.0);
  }
  {
    double sum = 0;
    for (double a : alpha) sum += a;
    alpha_u = has_uniform ? std::max(alpha_u, o.initial_uniform_weight) : 0.0;
    for (double& a : alpha) a *= (1 - alpha_u) / sum;
  }
  return true;
}

/// One block's E-step and the M-step's sums of it (em_fit_simd.cpp, on the SIMD target in use).
void e_step_block(EmWorkspace& work, const Source& src, std::size_t n, std::size_t b,
                  const std::vector<QuadraticFormCoefficients<double>>& coef, double log_u, bool has_uniform,
                  std::size_t stride) {
  BMM_SIMD_DISPATCH(em_e_step_block(work, src, n, b, coef, log_u, has_uniform, stride))
}

/// The M-step from the summed block results: new weights and ML fits, vanished components dropped.
void m_step(const std::vector<double>& sums, double total_weight, const EmOptions& o, EmParameters& p,
            MixtureFitSummary& summary) {
  std::vector<Bingham>& comps = p.comps;
  std::vector<double>& alpha = p.alpha;
  double& alpha_u = p.alpha_u;
  bool& has_uniform = p.has_uniform;
  const std::size_t K = comps.size();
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
      ++summary.dropped;
      continue;
    }
    next.push_back(fit_bingham(mo.scatter(), o.fit));
    next_alpha.push_back(a);
  }
  double a_u = has_uniform ? sums[11 * K] / total_weight : 0.0;
  if (has_uniform && a_u < o.min_weight) {
    has_uniform = false;
    ++summary.dropped;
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
    --summary.dropped;
  }
  double sum = a_u;
  for (double a : next_alpha) sum += a;
  for (double& a : next_alpha) a /= sum;
  alpha_u = a_u / sum;
  comps = std::move(next);
  alpha = std::move(next_alpha);
}

}  // namespace
}  // namespace fit_impl

BinghamMixture EmFitter::run(const BinghamMixture& initial, QuaternionSpan<double> samples,
                             std::span<const double> weights, double total_weight) {
  const EmOptions& o = options_;
  Workspace& work = *work_;
  summary_ = MixtureFitSummary{};
  summary_.fitter = name();
  summary_.samples = samples.size();

  EmParameters p;
  if (!start_parameters(initial, samples, weights, o, p)) {
    summary_.uniform_weight = 1;
    summary_.converged = true;
    return BinghamMixture(Bingham::uniform());
  }
  std::vector<Bingham>& comps = p.comps;
  std::vector<double>& alpha = p.alpha;
  const double& alpha_u = p.alpha_u;
  const bool& has_uniform = p.has_uniform;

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
    tbb::parallel_for(std::size_t{0}, nb,
                      [&](std::size_t b) { e_step_block(work, src, n, b, coef, log_u, has_uniform, stride); });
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
    m_step(sums, total_weight, o, p, summary_);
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