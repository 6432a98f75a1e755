// What every mixture fitter shares at setup: option validation, the choice of a fitter by value,
// and the input check of a fit (formulas and constants in bmm/engine/mixture_fit.hpp). The fitters:
// sample_consensus.cpp (with consensus_candidates.cpp, consensus_classify.cpp) and em_fit.cpp (with
// kmeans_plus_plus.cpp).
#include "bmm/engine/mixture_fit.hpp"

#include "format_number.hpp"
#include "mixture_fit_support.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace bmm {

using detail::format_number;

namespace fit_impl {

namespace {

/// Throws the error of the first bad sample or weight from index `first` on (there is one).
[[noreturn]] void throw_first_bad(const std::string& prefix, QuaternionSpan<double> q, std::span<const double> weights,
                                  std::size_t first, double lo, double hi) {
  const auto f = [&prefix] { return prefix; };
  for (std::size_t i = first;; ++i) {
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

}  // namespace

InputInfo validate_input(const char* where, QuaternionSpan<double> q, std::span<const double> weights,
                         std::vector<InputBlock>& blocks, std::vector<double>* block_weights, double* prefix) {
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
    if (blocks[b].bad > 0) throw_first_bad(f(), q, weights, b * kBlock, lo, hi);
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

}  // namespace fit_impl

using namespace fit_impl;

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

}  // namespace bmm
