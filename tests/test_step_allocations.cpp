// The filters' step path allocates no heap memory after the first step (issue: embedding in
// latency-sensitive robot code). Proved with counting allocators replacing, for this executable,
// every global operator new and — outside sanitizer builds, which own malloc themselves — the C
// allocation functions too, so allocations inside oneTBB and other libraries are counted as well.
//
// Set BMM_ALLOCATION_TRACE=1 to print a backtrace of every counted allocation (for finding one).
#include "bmm/engine/filters.hpp"
#include "bmm/models/measurement_models.hpp"

#include <doctest/doctest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <numbers>
#include <vector>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define BMM_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define BMM_COUNT_MALLOC 0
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

std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
bool trace = false;
thread_local bool in_trace = false;

void count_one() {
  if (!counting.load(std::memory_order_relaxed)) return;
  allocations.fetch_add(1, std::memory_order_relaxed);
#if BMM_COUNT_MALLOC
  if (trace && !in_trace) {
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

/// Counts the allocations made while it is alive.
struct AllocationCounter {
  AllocationCounter() {
    allocations = 0;
    counting = true;
  }
  ~AllocationCounter() { counting = false; }
  long count() const { return allocations.load(); }
};

}  // namespace

#if BMM_COUNT_MALLOC
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  count_one();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  count_one();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  count_one();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  count_one();
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  count_one();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** p, std::size_t alignment, std::size_t n) {
  count_one();
  *p = __libc_memalign(alignment, n);
  return *p ? 0 : 12;  // ENOMEM
}
void free(void* p) { __libc_free(p); }
}
#endif

// Every replaceable global allocation function goes through these two; they count once and then
// allocate without going through the counted C functions.
namespace {
void* raw_allocate(std::size_t n, std::size_t alignment) {
#if BMM_COUNT_MALLOC
  return alignment <= alignof(std::max_align_t) ? __libc_malloc(n) : __libc_memalign(alignment, n);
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

namespace {

// 28 training directions over the upper half-sphere (a Fibonacci lattice), as the paper's views.
std::vector<Eigen::Vector3d> half_sphere_directions(int n) {
  std::vector<Eigen::Vector3d> d;
  const double golden = std::numbers::pi * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (i + 0.5) / n;
    const double r = std::sqrt(1 - z * z);
    d.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return d;
}

/// One view measurement as a perception stage delivers it: the camera orientation and the class
/// probabilities (peaked on the true view, the rest sharing 20%).
struct ViewMeasurement {
  bmm::Quaternion camera;
  std::vector<double> probabilities;
};

/// One object seen from changing cameras.
std::vector<ViewMeasurement> view_sequence(const std::vector<Eigen::Vector3d>& directions, int steps) {
  const bmm::Quaternion truth = bmm::Quaternion(0.9, 0.1, -0.3, 0.2).normalized();
  std::vector<ViewMeasurement> z;
  for (int t = 0; t < steps; ++t) {
    const int view = (5 * t) % static_cast<int>(directions.size());
    // The camera looks at the object along -c with c = R_obj d (the convention of sequence.hpp).
    const Eigen::Vector3d c = truth.rotate(directions[view]);
    ViewMeasurement m;
    m.camera = bmm::shortest_arc(Eigen::Vector3d(0, 0, 1), -c);  // -R_cam e_z = c
    m.probabilities.assign(directions.size(), 0.2 / (directions.size() - 1));
    m.probabilities[view] = 0.8;
    z.push_back(m);
  }
  return z;
}

/// The control loop under test: build the measurement mixture in place, fuse it. Counts the heap
/// allocations of every iteration after the first.
void check_loop(bmm::OrientationFilter& filter, const bmm::ViewClassificationModel& model,
                const std::vector<ViewMeasurement>& z) {
  bmm::BinghamMixture likelihood;
  for (std::size_t t = 0; t < z.size(); ++t) {
    CAPTURE(t);
    long count = 0;
    {
      AllocationCounter counter;
      model.measurement_mixture(z[t].camera, z[t].probabilities, likelihood);
      filter.step(likelihood);
      count = counter.count();
    }
    if (t > 0) CHECK(count == 0);
  }
}

}  // namespace

TEST_CASE("a control loop (measurement mixture in place, SMC or M+R step) allocates nothing after its first step") {
  trace = std::getenv("BMM_ALLOCATION_TRACE") != nullptr;
  const std::vector<Eigen::Vector3d> directions = half_sphere_directions(28);
  bmm::ViewModelOptions vo;
  vo.directions = directions;
  const bmm::ViewClassificationModel model(vo);
  const std::vector<ViewMeasurement> z = view_sequence(directions, 12);

  for (const int threads : {1, 2}) {
    CAPTURE(threads);
    SUBCASE("SMC") {
      bmm::SmcOptions o;
      o.particles = 20000;
      o.threads = threads;
      o.seed = 7;
      bmm::SmcFilter filter(o);
      check_loop(filter, model, z);
      CHECK(std::isfinite(filter.posterior().log_density(bmm::Quaternion(1, 0, 0, 0))));
    }
    SUBCASE("M+R") {
      bmm::MultiplyReduceOptions o;
      o.n_max = 10;
      o.threads = threads;
      bmm::MultiplyReduceFilter filter(o);
      check_loop(filter, model, z);
      CHECK(filter.posterior().size() <= 10);
    }
  }
}

TEST_CASE("the counting allocator counts") {
  // The test above is only meaningful if an allocation is seen: a vector, and a C malloc.
  long count = 0;
  {
    AllocationCounter counter;
    std::vector<double> v(1000, 1.0);
    CHECK(v.size() == 1000);
    count = counter.count();
  }
  CHECK(count >= 1);
#if BMM_COUNT_MALLOC
  {
    AllocationCounter counter;
    void* volatile p = std::malloc(64);
    std::free(p);
    count = counter.count();
  }
  CHECK(count == 1);
#endif
}
