// The Runnalls reducer's options, its workspace and the forwarding of a reduction to the SIMD target
// chosen at run time (runnalls_reducer_simd.cpp, where the greedy driver is).
#include "bmm/engine/reduction.hpp"

#include "format_number.hpp"
#include "reduction_support.hpp"
#include "runnalls_table.hpp"
#include "simd_dispatch.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

BMM_SIMD_DECLARE(void runnalls_reduce(reduction_impl::RunnallsTable&, const BinghamMixture&, std::size_t,
                                      const RunnallsOptions&, ReductionSummary&, std::span<std::uint32_t>,
                                      BinghamMixture&);)

namespace bmm {

struct RunnallsReducer::Workspace : reduction_impl::RunnallsTable {};

using detail::format_number;
using namespace reduction_impl;

std::string RunnallsOptions::validate() const {
  if (!(std::isfinite(negligible_weight) && negligible_weight >= 0 && negligible_weight < 1))
    return "RunnallsOptions.negligible_weight = " + format_number(negligible_weight) + " must be in [0, 1)";
  if (const std::string e = fit.validate(); !e.empty()) return "RunnallsOptions.fit: " + e;
  if (grain_size < 1) return "RunnallsOptions.grain_size must be >= 1 (got 0)";
  return {};
}

RunnallsReducer::RunnallsReducer(const RunnallsOptions& options)
    : options_(options), work_(std::make_unique<Workspace>()) {
  throw_if_invalid(options_.validate());
}
RunnallsReducer::~RunnallsReducer() = default;
RunnallsReducer::RunnallsReducer(RunnallsReducer&&) noexcept = default;
RunnallsReducer& RunnallsReducer::operator=(RunnallsReducer&&) noexcept = default;

void RunnallsReducer::reserve(std::size_t max_components) {
  MixtureReducer::reserve(max_components);
  work_->reserve(max_components);
}

void RunnallsReducer::reduce_components(const BinghamMixture& mixture, std::size_t n_max, ReductionSummary& summary,
                                        std::span<std::uint32_t> assignment, BinghamMixture& out) {
  if (mixture.size() <= n_max) return unchanged(mixture, assignment, out);
  BMM_SIMD_DISPATCH(runnalls_reduce(*work_, mixture, n_max, options_, summary, assignment, out))
}

}  // namespace bmm
