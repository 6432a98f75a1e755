#include "bmm/models/warm_up.hpp"

#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/partitioner.h>

#include <atomic>
#include <thread>

namespace bmm {

bool warm_up_threads(oneapi::tbb::task_arena* arena, std::chrono::milliseconds timeout) {
  const auto run = [timeout] {
    const int slots = oneapi::tbb::this_task_arena::max_concurrency();
    std::atomic<int> arrived{0};
    std::atomic<bool> timed_out{false};
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    // One chunk per slot (static partitioner); a chunk waits for the others' threads, so a thread
    // that took two chunks waits once, until the deadline.
    oneapi::tbb::parallel_for(
        0, slots,
        [&](int) {
          arrived.fetch_add(1, std::memory_order_acq_rel);
          while (arrived.load(std::memory_order_acquire) < slots && std::chrono::steady_clock::now() < deadline)
            std::this_thread::yield();
          if (arrived.load(std::memory_order_acquire) < slots) timed_out.store(true, std::memory_order_relaxed);
        },
        oneapi::tbb::static_partitioner{});
    return !timed_out.load();
  };
  if (arena == nullptr) return run();
  return arena->execute(run);
}

}  // namespace bmm
