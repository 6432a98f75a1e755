#include "bmm/engine/orientation_filter.hpp"

#include "filter_support.hpp"

#include <oneapi/tbb/global_control.h>

#include <algorithm>

namespace bmm {

int arena_threads(int threads) {
  const std::size_t allowed =
      oneapi::tbb::global_control::active_value(oneapi::tbb::global_control::max_allowed_parallelism);
  const int cap = static_cast<int>(std::clamp<std::size_t>(allowed, 1, 1 << 20));
  return threads <= 0 ? cap : std::min(threads, cap);
}

namespace filter_detail {

oneapi::tbb::task_arena* choose_arena(oneapi::tbb::task_arena* host, int threads,
                                      std::unique_ptr<oneapi::tbb::task_arena>& owned) {
  if (host) return host;
  // (Copied to a prvalue first: TBB declares `automatic` without an out-of-line definition.)
  const int automatic = int{oneapi::tbb::task_arena::automatic};
  owned = std::make_unique<oneapi::tbb::task_arena>(threads == 0 ? automatic : arena_threads(threads));
  return owned.get();
}

std::string check_threads(int threads) {
  if (threads < 0) return "threads = " + std::to_string(threads) + " must be >= 0 (0 = all cores)";
  return {};
}

}  // namespace filter_detail
}  // namespace bmm
