// Pruning: keep the n_max heaviest components (bmm/engine/reduction.hpp).
#include "bmm/engine/reduction.hpp"

#include "format_number.hpp"
#include "reduction_support.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

namespace bmm {

using detail::format_number;
using reduction_impl::throw_if_invalid;
using reduction_impl::unchanged;

std::string PruningOptions::validate() const {
  if (!(std::isfinite(min_weight) && min_weight >= 0 && min_weight < 1))
    return "PruningOptions.min_weight = " + format_number(min_weight) + " must be in [0, 1)";
  return {};
}

PruningReducer::PruningReducer(const PruningOptions& options) : options_(options) {
  throw_if_invalid(options_.validate());
}

void PruningReducer::reserve(std::size_t max_components) {
  MixtureReducer::reserve(max_components);
  order_.reserve(max_components);
  weights_.reserve(max_components);
  components_.reserve(max_components);
}

void PruningReducer::reduce_components(const BinghamMixture& mixture, std::size_t n_max, ReductionSummary& summary,
                                       std::span<std::uint32_t> assignment, BinghamMixture& out) {
  const std::size_t n = mixture.size();
  if (n <= n_max && options_.min_weight == 0) return unchanged(mixture, assignment, out);
  order_.resize(n);
  std::iota(order_.begin(), order_.end(), std::uint32_t{0});
  // Heaviest first; equal weights keep their input order, so the result is reproducible.
  // (std::stable_sort may allocate a buffer; a sort on (weight, index) does not.)
  std::sort(order_.begin(), order_.end(), [&](std::uint32_t i, std::uint32_t j) {
    return mixture.weight(i) != mixture.weight(j) ? mixture.weight(i) > mixture.weight(j) : i < j;
  });
  std::size_t keep = std::min(n, n_max);
  while (keep > 1 && !(mixture.weight(order_[keep - 1]) > 0 && mixture.weight(order_[keep - 1]) >= options_.min_weight))
    --keep;  // zero weights and those below min_weight go; the heaviest stays
  for (std::size_t r = 0; r < keep; ++r) assignment[order_[r]] = 0;  // marked; numbered below
  weights_.clear();
  components_.clear();
  for (std::size_t l = 0; l < n; ++l) {  // the kept components in input order
    if (assignment[l] == kRemoved) {
      summary.removed_weight += mixture.weight(l);
      continue;
    }
    assignment[l] = static_cast<std::uint32_t>(weights_.size());
    weights_.push_back(mixture.weight(l));
    components_.push_back(mixture.component(l));
  }
  summary.removed = n - keep;
  // KL(output || input) <= -log(kept weight); log1p keeps it accurate when little is dropped.
  summary.total_cost = summary.final_cost = -std::log1p(-std::min(summary.removed_weight, 1.0));
  out.assign_unnormalized(weights_, components_);
}

}  // namespace bmm
