#pragma once
// Ready oneTBB for real-time use before the first step: its scheduler initialized (which loads its
// plugins) and the arena's worker threads started, so that the first parallel stage pays for
// neither (both allocate, and take milliseconds, on first use in a process).
#include <oneapi/tbb/task_arena.h>

#include <chrono>

namespace bmm {

/// Runs one task per slot of `arena` (null: the calling thread's current arena), each waiting until
/// every slot has a thread or `timeout` has passed, whichever is first: afterwards the arena's
/// threads exist. Returns whether every slot had a thread before the timeout (false if other arenas
/// kept the process's workers busy; nothing is wrong then, the first step just starts them). The filters call it from
/// their constructors and MapEstimator::reserve does; a host that creates its own arena for them
/// may call it too. Thread-safe; the same arena may be warmed up from several threads.
bool warm_up_threads(oneapi::tbb::task_arena* arena = nullptr,
                    std::chrono::milliseconds timeout = std::chrono::milliseconds(50));

}  // namespace bmm
