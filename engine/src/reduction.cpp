// The reducer interface's checks and bookkeeping, and the choice of a reducer by value. The
// reducers: runnalls_reducer.cpp (with runnalls_costs.cpp, runnalls_table.hpp) and pruning.cpp.
#include "bmm/engine/reduction.hpp"

#include "reduction_support.hpp"

#include <memory>
#include <stdexcept>
#include <string>

namespace bmm {

using reduction_impl::throw_if_invalid;

// --- The interface ---------------------------------------------------------------------------------

void MixtureReducer::reduce(const BinghamMixture& mixture, std::size_t n_max, BinghamMixture& out) {
  if (&out == &mixture)
    throw std::invalid_argument(std::string(name()) + " reduce: the output mixture is the input; expected a different object");
  if (mixture.empty()) throw std::invalid_argument(std::string(name()) + " reduce: the mixture has no components");
  if (n_max == 0) throw std::invalid_argument(std::string(name()) + " reduce: n_max = 0; expected at least 1 component");
  if (mixture.size() >= kRemoved)
    throw std::invalid_argument(std::string(name()) + " reduce: " + std::to_string(mixture.size()) +
                                " components; at most 2^32 - 2 are supported");
  summary_ = ReductionSummary{};
  summary_.reducer = name();
  summary_.input_components = mixture.size();
  assignment_.assign(mixture.size(), kRemoved);
  reduce_components(mixture, n_max, summary_, assignment_, out);
  summary_.output_components = out.size();
}

BinghamMixture MixtureReducer::reduce(const BinghamMixture& mixture, std::size_t n_max) {
  BinghamMixture out;
  reduce(mixture, n_max, out);
  return out;
}

void MixtureReducer::reserve(std::size_t max_components) { assignment_.reserve(max_components); }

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