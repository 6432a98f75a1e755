#pragma once
// What both filters share: wall-clock timing, the per-(step, stage) seeds, the arena choice and the
// bookkeeping of a reset.
#include "bmm/engine/orientation_filter.hpp"
#include "bmm/kernels/random.hpp"
#include "bmm/models/mixture.hpp"

#include <oneapi/tbb/task_arena.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace bmm::filter_detail {

using Clock = std::chrono::steady_clock;
inline double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Independent 64-bit seeds for (base seed, step, stage): splitmix64 of a distinct input each.
inline std::uint64_t derived_seed(std::uint64_t seed, std::size_t step, int stage) {
  return splitmix64(seed + 0x9E3779B97F4A7C15ull * (4 * static_cast<std::uint64_t>(step) + static_cast<std::uint64_t>(stage)));
}

/// The seed of the k-th prediction after `step` steps: splitmix64 of inputs salted apart from
/// derived_seed's, so that a filter without predictions draws exactly what it always did.
inline std::uint64_t prediction_seed(std::uint64_t seed, std::size_t step, std::size_t k) {
  return splitmix64(splitmix64(seed ^ 0xD6E8FEB86659FD93ull) +
                    0x9E3779B97F4A7C15ull * ((static_cast<std::uint64_t>(step) << 20) + static_cast<std::uint64_t>(k)));
}

/// The SMC stages' seed slots: step 0's prior, then per step.
enum Stage { kPrior = 0, kResampling = 1, kFit = 2, kSampling = 3 };

/// The host's arena if given, else a new one of `threads` threads owned by `owned`.
oneapi::tbb::task_arena* choose_arena(oneapi::tbb::task_arena* host, int threads,
                                      std::unique_ptr<oneapi::tbb::task_arena>& owned);

/// Empty if `threads` is valid, else why not.
std::string check_threads(int threads);

/// `mixture` becomes the uniform prior, assigned in place (a new mixture would allocate).
inline void assign_uniform_prior(BinghamMixture& mixture) {
  mixture.clear_for_assignment();
  mixture.append(1.0, Bingham::uniform());
  mixture.finish_assignment();
}

/// The summary of a filter that has taken no step yet: only the thread counts carry over.
inline StepSummary summary_before_first_step(const StepSummary& current) {
  StepSummary s;
  s.threads_requested = current.threads_requested;
  s.threads_used = current.threads_used;
  return s;
}

}  // namespace bmm::filter_detail
