#pragma once
// Private to the reduction stage: what the reducers (runnalls_reducer.cpp, pruning.cpp) share.
#include "bmm/engine/reduction.hpp"

#include <cstdint>
#include <numeric>
#include <span>
#include <stdexcept>
#include <string>

namespace bmm::reduction_impl {

inline void throw_if_invalid(const std::string& error) {
  if (!error.empty()) throw std::invalid_argument(error);
}

/// Every input component kept, in order: the "nothing to do" result (a plain copy, bit for bit;
/// it reuses out's storage once that has held as many components).
inline void unchanged(const BinghamMixture& mixture, std::span<std::uint32_t> assignment, BinghamMixture& out) {
  std::iota(assignment.begin(), assignment.end(), std::uint32_t{0});
  out = mixture;
}

}  // namespace bmm::reduction_impl
