#include "bmm/engine/reduction.hpp"

#include "format_number.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace bmm {
namespace {

using detail::format_number;

/// The merged scatter (w_a S_a + w_b S_b) / (w_a + w_b), symmetrized; the one expression both the
/// cost and the merge use, so a merge realizes exactly the moments its cost was computed for.
Eigen::Matrix4d merged_scatter(double w_a, const Eigen::Matrix4d& S_a, double w_b, const Eigen::Matrix4d& S_b) {
  const double total = w_a + w_b;
  const Eigen::Matrix4d S = (w_a / total) * S_a + (w_b / total) * S_b;
  return 0.5 * (S + S.transpose());
}

/// Runnalls' cost (eq. 14) from the components' scatters and entropies:
///   w_a (phi - H_a) + w_b (phi - H_b),  phi = log F(K_ab) - sum_k k_ab,k m_ab,k,
/// K_ab the concentrations fitted to the eigenvalues m_ab of the merged scatter. Written as two
/// weighted differences rather than (w_a + w_b) phi - w_a H_a - w_b H_b so that a component of tiny
/// weight contributes a tiny cost instead of the rounding error of a large difference.
double pair_cost(double w_a, const Eigen::Matrix4d& S_a, double H_a, double w_b, const Eigen::Matrix4d& S_b,
                 double H_b, const FitOptions& fit) {
  if (!(w_a + w_b > 0)) return 0;  // two zero weights: nothing to lose (zero weights are removed first)
  const Eigen::Matrix4d S = merged_scatter(w_a, S_a, w_b, S_b);
  // The same eigenvalue normalization as fit_bingham: clamp rounding negatives, unit sum.
  Eigen::Vector4d m = Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(S, Eigen::EigenvaluesOnly).eigenvalues();
  m = m.cwiseMax(0.0);
  m /= m.sum();
  const Eigen::Vector3d k = fit_concentrations(m.head<3>(), fit);
  const double phi = log_normalizer(k) - k.dot(m.head<3>());
  const double cost = w_a * (phi - H_a) + w_b * (phi - H_b);
  return cost > 0 ? cost : 0.0;  // KL >= 0: a negative value is rounding
}

void check_merge_weights(double w_i, double w_j) {
  for (const double w : {w_i, w_j})
    if (!(std::isfinite(w) && w >= 0))
      throw std::invalid_argument("merge: weight " + format_number(w) + " must be finite and >= 0");
  if (!(w_i + w_j > 0)) throw std::invalid_argument("merge: the two weights sum to zero; expected a positive sum");
}

void throw_if_invalid(const std::string& error) {
  if (!error.empty()) throw std::invalid_argument(error);
}

/// Every input component kept, in order: the "nothing to do" result.
BinghamMixture unchanged(const BinghamMixture& mixture, std::span<std::uint32_t> assignment) {
  std::iota(assignment.begin(), assignment.end(), std::uint32_t{0});
  return mixture;
}

}  // namespace

// --- The interface ---------------------------------------------------------------------------------

BinghamMixture MixtureReducer::reduce(const BinghamMixture& mixture, std::size_t n_max) {
  if (mixture.empty()) throw std::invalid_argument(std::string(name()) + " reduce: the mixture has no components");
  if (n_max == 0) throw std::invalid_argument(std::string(name()) + " reduce: n_max = 0; expected at least 1 component");
  if (mixture.size() >= kRemoved)
    throw std::invalid_argument(std::string(name()) + " reduce: " + std::to_string(mixture.size()) +
                                " components; at most 2^32 - 2 are supported");
  summary_ = ReductionSummary{};
  summary_.reducer = name();
  summary_.input_components = mixture.size();
  assignment_.assign(mixture.size(), kRemoved);
  BinghamMixture out = reduce_components(mixture, n_max, summary_, assignment_);
  summary_.output_components = out.size();
  return out;
}

// --- Runnalls --------------------------------------------------------------------------------------

Bingham merge_components(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j, const FitOptions& fit) {
  check_merge_weights(w_i, w_j);
  throw_if_invalid(fit.validate());
  return fit_bingham(merged_scatter(w_i, b_i.scatter(), w_j, b_j.scatter()), fit);
}

double merge_cost(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j, const FitOptions& fit) {
  check_merge_weights(w_i, w_j);
  throw_if_invalid(fit.validate());
  return pair_cost(w_i, b_i.scatter(), b_i.entropy(), w_j, b_j.scatter(), b_j.entropy(), fit);
}

std::string RunnallsOptions::validate() const {
  if (!(std::isfinite(negligible_weight) && negligible_weight >= 0 && negligible_weight < 1))
    return "RunnallsOptions.negligible_weight = " + format_number(negligible_weight) + " must be in [0, 1)";
  if (const std::string e = fit.validate(); !e.empty()) return "RunnallsOptions.fit: " + e;
  if (grain_size < 1) return "RunnallsOptions.grain_size must be >= 1 (got 0)";
  return {};
}

/// Per slot (the participating input components in input order; a merge keeps the lower slot of the
/// pair): the current weight, scatter, entropy and Bingham, the live slots, and each slot's cheapest
/// live partner. The cost table holds cost(s, t) at s * n + t and t * n + s for live s != t: memory
/// and the first pass are O(n^2) in the participants.
struct RunnallsReducer::Workspace {
  std::size_t n = 0;
  std::vector<double> weight;
  std::vector<Eigen::Matrix4d> scatter;
  std::vector<double> entropy;
  std::vector<Bingham> component;
  std::vector<std::uint32_t> live;  // live slots, ascending
  std::vector<std::uint32_t> best;
  std::vector<double> cost;

  double& at(std::uint32_t s, std::uint32_t t) { return cost[static_cast<std::size_t>(s) * n + t]; }

  /// Cheapest live partner of s; ties go to the lower slot.
  void rescan(std::uint32_t s) {
    std::uint32_t arg = s;
    double low = std::numeric_limits<double>::infinity();
    for (const std::uint32_t t : live) {
      if (t == s) continue;
      const double c = at(s, t);
      if (c < low) low = c, arg = t;
    }
    best[s] = arg;
  }
};

RunnallsReducer::RunnallsReducer(const RunnallsOptions& options)
    : options_(options), work_(std::make_unique<Workspace>()) {
  throw_if_invalid(options_.validate());
}
RunnallsReducer::~RunnallsReducer() = default;
RunnallsReducer::RunnallsReducer(RunnallsReducer&&) noexcept = default;
RunnallsReducer& RunnallsReducer::operator=(RunnallsReducer&&) noexcept = default;

BinghamMixture RunnallsReducer::reduce_components(const BinghamMixture& mixture, std::size_t n_max,
                                                  ReductionSummary& summary, std::span<std::uint32_t> assignment) {
  if (mixture.size() <= n_max) return unchanged(mixture, assignment);
  Workspace& w = *work_;

  // The inputs that take part (ascending): weight > 0 (a zero weight is removed exactly, without a
  // merge), then the negligible ones removed, lightest first (ties: the later input first), while
  // more than n_max remain. assignment[l] = 0 marks a participant until slots are numbered.
  std::vector<std::uint32_t>& inputs = w.live;
  inputs.clear();
  for (std::uint32_t l = 0; l < mixture.size(); ++l) {
    if (mixture.weight(l) > 0) {
      inputs.push_back(l);
      assignment[l] = 0;
    } else {
      ++summary.removed;
    }
  }
  if (inputs.size() > n_max && options_.negligible_weight > 0) {
    const double floor = options_.negligible_weight * *std::max_element(mixture.weights().begin(), mixture.weights().end());
    std::vector<std::uint32_t>& light = w.best;  // scratch
    light.clear();
    for (const std::uint32_t l : inputs)
      if (mixture.weight(l) < floor) light.push_back(l);
    std::sort(light.begin(), light.end(), [&](std::uint32_t a, std::uint32_t b) {
      return mixture.weight(a) != mixture.weight(b) ? mixture.weight(a) < mixture.weight(b) : a > b;
    });
    const std::size_t drop = std::min(light.size(), inputs.size() - n_max);
    for (std::size_t r = 0; r < drop; ++r) {
      assignment[light[r]] = kRemoved;
      summary.removed_weight += mixture.weight(light[r]);
    }
    summary.removed += drop;
    std::erase_if(inputs, [&](std::uint32_t l) { return assignment[l] == kRemoved; });
  }

  // Slots 0 .. n - 1 hold the participants in input order, so the cost table is n x n.
  const std::size_t n = inputs.size();
  w.n = n;
  w.weight.resize(n);
  w.scatter.resize(n);
  w.entropy.resize(n);
  w.component.clear();
  for (std::uint32_t s = 0; s < n; ++s) {
    const std::uint32_t l = inputs[s];
    w.weight[s] = mixture.weight(l);
    w.component.push_back(mixture.component(l));
    w.scatter[s] = w.component[s].scatter();
    w.entropy[s] = w.component[s].entropy();
    assignment[l] = s;  // a slot, mapped to an output index at the end
  }
  std::iota(w.live.begin(), w.live.end(), std::uint32_t{0});  // w.live is `inputs`: n entries
  w.best.assign(n, 0);

  const FitOptions& fit = options_.fit;
  auto cost_of = [&](std::uint32_t s, std::uint32_t t) {
    return pair_cost(w.weight[s], w.scatter[s], w.entropy[s], w.weight[t], w.scatter[t], w.entropy[t], fit);
  };

  if (w.live.size() > n_max) {
    // All pair costs, once. Row r of the live list against the rows after it; rows have different
    // lengths, so one row per task and let the scheduler balance. Each entry is computed alone,
    // so the table does not depend on the thread count.
    w.cost.resize(n * n);
    const std::size_t L = w.live.size();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, L, 1), [&](const tbb::blocked_range<std::size_t>& rows) {
      for (std::size_t r = rows.begin(); r != rows.end(); ++r) {
        const std::uint32_t s = w.live[r];
        for (std::size_t c = r + 1; c < L; ++c) {
          const std::uint32_t t = w.live[c];
          w.at(s, t) = w.at(t, s) = cost_of(s, t);
        }
      }
    });
    summary.cost_evaluations += L * (L - 1) / 2;
    for (const std::uint32_t s : w.live) w.rescan(s);
  }

  while (w.live.size() > n_max) {
    // The cheapest pair: the least row minimum, ties to the lower slot (sequential, deterministic).
    std::uint32_t s_min = w.live.front();
    for (const std::uint32_t s : w.live)
      if (w.at(s, w.best[s]) < w.at(s_min, w.best[s_min])) s_min = s;
    const std::uint32_t a = std::min(s_min, w.best[s_min]);
    const std::uint32_t b = std::max(s_min, w.best[s_min]);
    const double c = w.at(a, b);

    // Merge b into a: the moment match, then the fitted Bingham's own scatter and entropy, so that
    // later costs are exact KL sums for the component the mixture actually holds.
    w.component[a] = fit_bingham(merged_scatter(w.weight[a], w.scatter[a], w.weight[b], w.scatter[b]), fit);
    w.weight[a] += w.weight[b];
    w.weight[b] = 0;
    w.scatter[a] = w.component[a].scatter();
    w.entropy[a] = w.component[a].entropy();
    w.live.erase(std::find(w.live.begin(), w.live.end(), b));
    for (std::uint32_t& slot : assignment)
      if (slot == b) slot = a;
    ++summary.merges;
    summary.total_cost += c;
    summary.final_cost = c;
    if (w.live.size() <= n_max) break;  // no costs needed after the last merge

    // Only the costs that involve the new component change.
    const std::size_t L = w.live.size();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, L, options_.grain_size),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t k = r.begin(); k != r.end(); ++k) {
                          const std::uint32_t t = w.live[k];
                          if (t == a) continue;
                          w.at(a, t) = w.at(t, a) = t < a ? cost_of(t, a) : cost_of(a, t);
                        }
                      });
    summary.cost_evaluations += L - 1;
    for (const std::uint32_t t : w.live) {
      if (t == a) continue;
      if (w.best[t] == a || w.best[t] == b) {
        w.rescan(t);  // its partner changed or vanished
      } else {
        const double now = w.at(t, w.best[t]), with_a = w.at(t, a);
        if (with_a < now || (with_a == now && a < w.best[t])) w.best[t] = a;
      }
    }
    w.rescan(a);
  }

  // Live slots in ascending order become the output; assignment maps slots to output indices.
  std::vector<double> weights;
  std::vector<Bingham> components;
  weights.reserve(w.live.size());
  components.reserve(w.live.size());
  std::vector<std::uint32_t>& index_of_slot = w.best;  // reused: best[] is no longer needed
  for (const std::uint32_t s : w.live) {
    index_of_slot[s] = static_cast<std::uint32_t>(weights.size());
    weights.push_back(w.weight[s]);
    components.push_back(w.component[s]);
  }
  for (std::uint32_t& slot : assignment)
    if (slot != kRemoved) slot = index_of_slot[slot];
  return BinghamMixture::from_unnormalized(std::move(weights), std::move(components));
}

// --- Pruning ---------------------------------------------------------------------------------------

std::string PruningOptions::validate() const {
  if (!(std::isfinite(min_weight) && min_weight >= 0 && min_weight < 1))
    return "PruningOptions.min_weight = " + format_number(min_weight) + " must be in [0, 1)";
  return {};
}

PruningReducer::PruningReducer(const PruningOptions& options) : options_(options) {
  throw_if_invalid(options_.validate());
}

BinghamMixture PruningReducer::reduce_components(const BinghamMixture& mixture, std::size_t n_max,
                                                 ReductionSummary& summary, std::span<std::uint32_t> assignment) {
  const std::size_t n = mixture.size();
  if (n <= n_max && options_.min_weight == 0) return unchanged(mixture, assignment);
  order_.resize(n);
  std::iota(order_.begin(), order_.end(), std::uint32_t{0});
  // Heaviest first; equal weights keep their input order, so the result is reproducible.
  std::stable_sort(order_.begin(), order_.end(),
                   [&](std::uint32_t i, std::uint32_t j) { return mixture.weight(i) > mixture.weight(j); });
  std::size_t keep = std::min(n, n_max);
  while (keep > 1 && !(mixture.weight(order_[keep - 1]) > 0 && mixture.weight(order_[keep - 1]) >= options_.min_weight))
    --keep;  // zero weights and those below min_weight go; the heaviest stays
  for (std::size_t r = 0; r < keep; ++r) assignment[order_[r]] = 0;  // marked; numbered below
  std::vector<double> weights;
  std::vector<Bingham> components;
  weights.reserve(keep);
  components.reserve(keep);
  for (std::size_t l = 0; l < n; ++l) {  // the kept components in input order
    if (assignment[l] == kRemoved) {
      summary.removed_weight += mixture.weight(l);
      continue;
    }
    assignment[l] = static_cast<std::uint32_t>(weights.size());
    weights.push_back(mixture.weight(l));
    components.push_back(mixture.component(l));
  }
  summary.removed = n - keep;
  // KL(output || input) <= -log(kept weight); log1p keeps it accurate when little is dropped.
  summary.total_cost = summary.final_cost = -std::log1p(-std::min(summary.removed_weight, 1.0));
  return BinghamMixture::from_unnormalized(std::move(weights), std::move(components));
}

// --- By value --------------------------------------------------------------------------------------

std::string ReductionOptions::validate() const {
  switch (method) {
    case ReductionMethod::runnalls: return runnalls.validate();
    case ReductionMethod::pruning: return pruning.validate();
  }
  return "ReductionOptions.method must be runnalls or pruning (got enum value " +
         std::to_string(static_cast<int>(method)) + ")";
}

std::unique_ptr<MixtureReducer> make_reducer(const ReductionOptions& options) {
  throw_if_invalid(options.validate());
  if (options.method == ReductionMethod::pruning) return std::make_unique<PruningReducer>(options.pruning);
  return std::make_unique<RunnallsReducer>(options.runnalls);
}

}  // namespace bmm
