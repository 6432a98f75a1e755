#pragma once
// Counting allocators, for the tests that prove a path allocates nothing (and bench/bench_latency.cpp).
// Include in exactly ONE translation unit of an executable: it defines the replaceable global
// operator new / delete and — outside sanitizer builds, whose runtimes own malloc — the C allocation
// functions too, so allocations inside oneTBB and other libraries are counted as well.
//
// g_allocations counts every allocation of the process (all threads) from start-up; AllocationCounter
// measures a scope. Where the C functions are replaced, g_live_bytes and g_peak_bytes also track the
// heap bytes held (malloc_usable_size: each block with its allocator slack); HeapPeak measures a
// scope's peak above its start. With BMM_ALLOCATION_TRACE=1 in the environment, every allocation counted inside an
// AllocationCounter scope prints a backtrace on stderr (for finding one).
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

// An includer may define BMM_COUNT_MALLOC 0 first to count operator new only.
#ifndef BMM_COUNT_MALLOC
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define BMM_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define BMM_COUNT_MALLOC 0
#endif
#endif
#endif
#ifndef BMM_COUNT_MALLOC
#define BMM_COUNT_MALLOC 1
#endif

#if BMM_COUNT_MALLOC
#include <execinfo.h>
#include <malloc.h>
#include <unistd.h>
#endif

namespace {

std::atomic<long> g_allocations{0};
std::atomic<int> g_tracing_scopes{0};
std::atomic<long> g_live_bytes{0}, g_peak_bytes{0};
#if BMM_COUNT_MALLOC
thread_local bool in_trace = false;
#endif

void count_one() {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
#if BMM_COUNT_MALLOC
  if (g_tracing_scopes.load(std::memory_order_relaxed) > 0 && !in_trace) {
    in_trace = true;  // backtrace() may allocate on its first call
    void* frames[32];
    const int n = backtrace(frames, 32);
    static const char line[] = "--- counted allocation:\n";
    (void)!write(2, line, sizeof line - 1);
    backtrace_symbols_fd(frames, n, 2);
    in_trace = false;
  }
#endif
}

#if BMM_COUNT_MALLOC
void* note_allocated(void* p) {
  if (p) {
    const long now = g_live_bytes.fetch_add(static_cast<long>(malloc_usable_size(p)), std::memory_order_relaxed) +
                     static_cast<long>(malloc_usable_size(p));
    long peak = g_peak_bytes.load(std::memory_order_relaxed);
    while (now > peak && !g_peak_bytes.compare_exchange_weak(peak, now, std::memory_order_relaxed)) {
    }
  }
  return p;
}
void note_freed(void* p) {
  if (p) g_live_bytes.fetch_sub(static_cast<long>(malloc_usable_size(p)), std::memory_order_relaxed);
}
#endif

}  // namespace

/// The heap bytes held at its construction and the most held (by all threads) since, where the C
/// allocation functions are counted (BMM_COUNT_MALLOC); 0 elsewhere.
class HeapPeak {
 public:
  HeapPeak() : start_(g_live_bytes.load()) { g_peak_bytes.store(start_); }
  long start() const { return start_; }
  long held() const { return g_live_bytes.load() - start_; }
  long peak() const { return g_peak_bytes.load() - start_; }

 private:
  long start_;
};

/// Counts the allocations made (by any thread) while it is alive.
class AllocationCounter {
 public:
  AllocationCounter() : start_(g_allocations.load()), trace_(std::getenv("BMM_ALLOCATION_TRACE") != nullptr) {
    if (trace_) ++g_tracing_scopes;
  }
  ~AllocationCounter() {
    if (trace_) --g_tracing_scopes;
  }
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  long count() const { return g_allocations.load() - start_; }

 private:
  long start_;
  bool trace_;
};

#if BMM_COUNT_MALLOC
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  count_one();
  return note_allocated(__libc_malloc(n));
}
void* calloc(std::size_t n, std::size_t size) {
  count_one();
  return note_allocated(__libc_calloc(n, size));
}
void* realloc(void* p, std::size_t n) {
  count_one();
  const long before = p ? static_cast<long>(malloc_usable_size(p)) : 0;
  void* q = __libc_realloc(p, n);
  if (q || n == 0) {  // p is gone (a failed realloc keeps it)
    g_live_bytes.fetch_sub(before, std::memory_order_relaxed);
    note_allocated(q);
  }
  return q;
}
void* memalign(std::size_t alignment, std::size_t n) {
  count_one();
  return note_allocated(__libc_memalign(alignment, n));
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  count_one();
  return note_allocated(__libc_memalign(alignment, n));
}
int posix_memalign(void** p, std::size_t alignment, std::size_t n) {
  count_one();
  *p = note_allocated(__libc_memalign(alignment, n));
  return *p ? 0 : 12;  // ENOMEM
}
void free(void* p) {
  note_freed(p);
  __libc_free(p);
}
}
#endif

// Every replaceable global allocation function goes through these two; they count once and then
// allocate without going through the counted C functions.
namespace {
void* raw_allocate(std::size_t n, std::size_t alignment) {
#if BMM_COUNT_MALLOC
  return note_allocated(alignment <= alignof(std::max_align_t) ? __libc_malloc(n) : __libc_memalign(alignment, n));
#else
  void* p = nullptr;
  return posix_memalign(&p, alignment < sizeof(void*) ? sizeof(void*) : alignment, n) == 0 ? p : nullptr;
#endif
}
}  // namespace

void* operator new(std::size_t n) {
  count_one();
  if (void* p = raw_allocate(n ? n : 1, alignof(std::max_align_t))) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, std::align_val_t a) {
  count_one();
  if (void* p = raw_allocate(n ? n : 1, static_cast<std::size_t>(a))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return operator new(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return operator new(n);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace bmm::test {
using ::AllocationCounter;
using ::HeapPeak;
}
