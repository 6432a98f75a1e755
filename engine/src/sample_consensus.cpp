// The sample-consensus fitter's driver (the algorithm is at the top of bmm/engine/mixture_fit.hpp):
// the remaining samples in fixed blocks, then rounds of candidates (consensus_candidates.cpp), the
// classification of the remaining samples by the best one (consensus_classify.cpp) and its
// acceptance tests, and finally the stand-in and the uniform component.
#include "bmm/engine/mixture_fit.hpp"

#include "bmm/models/sampling.hpp"
#include "consensus.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <vector>

namespace bmm {

struct SampleConsensusFitter::Workspace : fit_impl::ConsensusWorkspace {};

using namespace fit_impl;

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
  if (weighted && work_->input_prefix.size() < max_samples) work_->input_prefix.resize(max_samples);  // touched too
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

namespace fit_impl {
namespace {

using Workspace = ConsensusWorkspace;

/// What the rounds of one fit carry from one to the next.
struct ConsensusState {
  /// The remaining samples; work.sets[current] receives the next round's.
  Blocks src;
  int current = 0;
  double remaining_weight = 0;
  bool converged = true;
  /// Inliers of rejected, too thinly supported components.
  double unsupported_weight = 0;
  std::optional<Bingham> heaviest_unsupported;
  double heaviest_unsupported_weight = 0;
};

/// The input as the first round's remaining samples (st.src); `weighted` becomes true when the
/// input is packed into weighted blocks.
void remaining_samples(Workspace& work, QuaternionSpan<double> samples, std::span<const double> weights,
                       const InputInfo& info, bool& weighted, ConsensusState& st, MixtureFitSummary& summary) {
  const std::size_t n_in = samples.size();
  // The remaining samples in fixed blocks (see Blocks). Samples of weight 0 never matter: they are
  // dropped up front, and exact copies that follow a sample directly (a resampled set: ancestors in
  // ascending order) are one sample of their summed weight — one copy, only when there are any,
  // packed as a zero-free, copy-free input would be.
  Blocks& src = st.src;
  int& current = st.current;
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
    summary.distinct_samples = k;
  } else {
    work.input_count.resize(blocks_of(n_in));
    for (std::size_t b = 0; b < work.input_count.size(); ++b) work.input_count[b] = std::min(kBlock, n_in - b * kBlock);
    src = Blocks{samples, weights, work.input_count, work.input_weight,
                 weighted ? std::span<const double>(work.input_prefix) : std::span<const double>(), n_in};
    summary.distinct_samples = n_in;
  }
}

/// Steps 1 and 2 of a round: the trials' candidates, the finalists refined and rescored; the
/// round's candidate (in work.trials), or null when no trial gave one.
const Bingham* round_candidate(Workspace& work, const Round& round, const SampleConsensusOptions& o,
                               MixtureFitSummary& summary) {
  work.trials.resize(o.trials_per_round);
  tbb::parallel_for(0, o.trials_per_round, [&](int t) { run_trial(work, round, o, t); });
  summary.candidates += static_cast<std::uint64_t>(o.trials_per_round);

  // 2. The best `finalists` candidates, refined on the scoring subset to their fixed point and
  // rescored; the best of them is the round's candidate (ties: the lower trial index).
  work.finalists.clear();
  for (int t = 0; t < o.trials_per_round; ++t)
    if (work.trials[t].valid) work.finalists.push_back(t);
  if (work.finalists.empty()) return nullptr;
  const std::size_t n_final = std::min<std::size_t>(static_cast<std::size_t>(o.finalists), work.finalists.size());
  std::partial_sort(work.finalists.begin(), work.finalists.begin() + static_cast<std::ptrdiff_t>(n_final),
                    work.finalists.end(), [&](int a, int b) {
                      return work.trials[a].score > work.trials[b].score ||
                             (work.trials[a].score == work.trials[b].score && a < b);
                    });
  tbb::parallel_for(std::size_t{0}, n_final, [&](std::size_t f) {
    Workspace::Trial& trial = work.trials[work.finalists[f]];
    Workspace::Scratch& scratch = work.local();
    trial.candidate = refine(trial.candidate, round.scoring, round.tau, o.refinement_passes, *round.candidate_fit, scratch);
    trial.score = score(trial.candidate, round.scoring, round.tau_score, scratch);
  });
  std::size_t best = 0;
  for (std::size_t f = 1; f < n_final; ++f) {
    const Workspace::Trial &t = work.trials[work.finalists[f]], &b = work.trials[work.finalists[best]];
    if (t.score > b.score || (t.score == b.score && work.finalists[f] < work.finalists[best])) best = f;
  }
  return &work.trials[work.finalists[best]].candidate;
}

/// The acceptance tests of the round's inliers, and the component they give (supported) or the
/// unsupported weight they join; false when the round is rejected (no component is left to find).
bool take_component(Workspace& work, const SampleConsensusOptions& o, double total_weight, const Moments& inliers,
                    const QuadraticFormCoefficients<double>& coef, double tau, ConsensusState& st,
                    MixtureFitSummary& summary) {
  std::vector<Bingham>& components = work.components;
  std::vector<double>& component_weights = work.component_weights;
  const double remaining_weight = st.remaining_weight;
  double& unsupported_weight = st.unsupported_weight;
  std::optional<Bingham>& heaviest_unsupported = st.heaviest_unsupported;
  double& heaviest_unsupported_weight = st.heaviest_unsupported_weight;
  // Acceptance: enough weight, and denser than uniform (rho by the reference set): else no
  // component is left to find.
  if (inliers.count == 0 || inliers.weight < o.min_weight * total_weight) return false;
  const double rho = inlier_region_share(work, coef, tau);
  if (inliers.weight < o.min_contrast * rho * remaining_weight) return false;
  // Support: at least min_inliers effective distinct samples. A heavy sample with a few
  // neighbours (one resampled particle copied ~1000 times) is real weight but no shape: its
  // inliers go to the uniform leftovers, and the search goes on (other components may remain).
  const bool supported = inliers.effective_count() >= static_cast<double>(o.min_inliers);
  if (supported) {
    components.push_back(fit_bingham(inliers.scatter(), o.fit));
    component_weights.push_back(inliers.weight);
  } else {
    unsupported_weight += inliers.weight;
    ++summary.unsupported;
    // Kept in case nothing is supported: a posterior collapsed onto a few particles (a likelihood
    // far narrower than the prior's spread) is information, and uniform would discard all of it.
    // Only with a full-rank scatter (>= 4 distinct samples): one or two points would give K at
    // the clamp, a needle the next SMC prior could never leave.
    if (inliers.count >= kMinimalSubset && (!heaviest_unsupported || inliers.weight > heaviest_unsupported_weight)) {
      heaviest_unsupported = fit_bingham(inliers.scatter(), o.fit);
      heaviest_unsupported_weight = inliers.weight;
    }
  }
  return true;
}

/// The round's outliers (in `dst`) become the remaining samples; false when the search stops.
bool remove_inliers(BlockBuffer& dst, bool weighted, double outlier_weight, const SampleConsensusOptions& o,
                    ConsensusState& st, MixtureFitSummary& summary) {
  Blocks& src = st.src;
  int& current = st.current;
  double& remaining_weight = st.remaining_weight;
  bool& converged = st.converged;
  // Remove the inliers: the next round works on the outliers.
  std::size_t outliers = 0;
  for (std::size_t c : dst.count) outliers += c;
  src = dst.view(weighted, outliers);
  current = 1 - current;
  remaining_weight = outlier_weight;
  if (summary.unsupported >= static_cast<std::size_t>(o.max_components)) {
    converged = false;  // as many rejections as components allowed: stop searching
    return false;
  }
  return true;
}

/// After the last round: the stand-in when nothing was supported, the uniform component of the
/// leftovers, the result into `out`.
void finish(Workspace& work, QuaternionSpan<double> samples, std::span<const double> weights, double total_weight,
            const SampleConsensusOptions& o, std::size_t min_samples, ConsensusState& st, MixtureFitSummary& summary,
            BinghamMixture& out) {
  std::vector<Bingham>& components = work.components;
  std::vector<double>& component_weights = work.component_weights;
  const Blocks& src = st.src;
  double& remaining_weight = st.remaining_weight;
  double& unsupported_weight = st.unsupported_weight;
  const std::optional<Bingham>& heaviest_unsupported = st.heaviest_unsupported;
  const double heaviest_unsupported_weight = st.heaviest_unsupported_weight;
  const bool converged = st.converged;
  // No supported component at all: the heaviest unsupported one stands in, or, for an input of fewer
  // distinct samples than a component needs (all copies of one particle), the ML fit of the whole
  // input (concentrations at the fit's clamp for one distinct sample). A posterior collapsed onto a
  // few particles (a likelihood far narrower than the prior's spread) is information, which a
  // uniform fit would forget. Both keep at least a min_weight share uniform: it keeps some particles
  // of the next SMC prior everywhere, so that the filter can still move away from a wrong collapse.
  // The stand-in's leftovers (remaining outliers + the other unsupported inliers) are that share
  // when they reach min_weight (the fit is then unchanged, bit for bit); else the stand-in is
  // scaled to 1 - min_weight of the total and the uniform component gets min_weight (after one
  // strongly concentrated view on a uniform prior the leftovers can be well below 1%:
  // tests/test_filters.cpp, "SMC leaves a wrong collapse ...").
  double uniform_top_up = 0;  // uniform weight beyond the leftovers, taken from the stand-in
  if (components.empty() && heaviest_unsupported) {
    components.push_back(*heaviest_unsupported);
    unsupported_weight -= heaviest_unsupported_weight;
    --summary.unsupported;
    const double leftovers = (src.total > 0 ? remaining_weight : 0.0) + unsupported_weight;
    const double uniform_floor = o.min_weight * total_weight;
    if (leftovers >= uniform_floor) {
      component_weights.push_back(heaviest_unsupported_weight);
    } else {
      component_weights.push_back((1 - o.min_weight) * total_weight);
      uniform_top_up = uniform_floor - leftovers;
    }
  } else if (components.empty() && summary.distinct_samples > 0 && summary.distinct_samples < min_samples) {
    components.push_back(fit_bingham(samples, weights, o.fit));
    component_weights.push_back((1 - o.min_weight) * remaining_weight);
    remaining_weight *= o.min_weight;
  }
  summary.converged = converged;
  summary.components = components.size();
  summary.unsupported_weight = unsupported_weight / total_weight;
  // Leftovers and unsupported inliers (and the stand-in's top-up): a uniform component of their weight share.
  const double leftover = (src.total > 0 ? remaining_weight : 0.0) + unsupported_weight + uniform_top_up;
  if (leftover > 0) {
    component_weights.push_back(leftover);
    components.push_back(Bingham::uniform());
  }
  out.assign_unnormalized(component_weights, components);
  for (std::size_t i = 0; i < out.size(); ++i)
    if (out.component(i).is_uniform()) summary.uniform_weight += out.weight(i);
}

}  // namespace
}  // namespace fit_impl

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
  // Candidates are only scored and classify samples: a relaxed Newton tolerance is plenty;
  // components get the full o.fit.
  FitOptions candidate_fit = o.fit;
  candidate_fit.tolerance = std::max(o.fit.tolerance, kCandidateFitTolerance);
  bool weighted = !weights.empty();

  ConsensusState st;
  remaining_samples(work, samples, weights, info, weighted, st, summary_);
  st.remaining_weight = info.total_weight;
  std::vector<double>& component_weights = work.component_weights;
  std::vector<Bingham>& components = work.components;
  component_weights.clear();
  components.clear();
  work.ensure_slots();
  const std::size_t min_samples = std::max(o.min_inliers, kMinimalSubset);

  for (int round = 0;; ++round) {
    if (static_cast<int>(components.size()) >= o.max_components) {
      st.converged = false;
      break;
    }
    if (st.src.total < min_samples || st.remaining_weight < o.min_weight * info.total_weight) break;
    summary_.iterations = round + 1;
    const std::uint64_t stream0 = static_cast<std::uint64_t>(round) * kStreamsPerRound;

    // 1. Scoring subset; candidates from random (local) subsets of it, scored on all of it.
    RandomStream subset_rng(seed, stream0);
    const std::size_t m = draw_scoring_subset(work, st.src, st.remaining_weight, o.scoring_samples, subset_rng);
    const QuaternionSpan<double> S = work.scoring.view().subspan(0, m);
    const std::size_t k_near = o.neighborhood == 0 ? 0 : std::min<std::size_t>(o.neighborhood, m - 1);
    const Round r{{S, std::span<const double>(work.scoring_weight.data(), m)}, k_near, seed, stream0, tau, tau_score,
                  &candidate_fit};
    // 2. The round's candidate.
    const Bingham* refined = round_candidate(work, r, o, summary_);
    if (!refined) break;
    // 3. Classify every remaining sample: inlier moments for the refit; the outliers go, block by
    // block, to the other buffer (the next round's samples if the component is accepted).
    const QuadraticFormCoefficients<double> coef = coefficients_of(*refined);
    BlockBuffer& dst = work.sets[st.current];
    double outlier_weight = 0;
    const Moments inliers = classify(work, st.src, weighted, coef, tau, dst, outlier_weight);
    if (!take_component(work, o, info.total_weight, inliers, coef, tau, st, summary_)) break;
    if (!remove_inliers(dst, weighted, outlier_weight, o, st, summary_)) break;
  }
  finish(work, samples, weights, info.total_weight, o, min_samples, st, summary_, out);
  summary_.seconds = seconds_since(start);
}

}  // namespace bmm
