#pragma once
// Private to the library: how a public function reaches the SIMD target chosen at run time.
//
// A SIMD translation unit (a layer's src/*_simd.cpp) is compiled once per target of
// BMM_SIMD_TARGETS (CMake, cmake/SimdTargets.cmake) with that target's -march and with BMM_SIMD_NS
// set to its namespace (bmm::simd_sse2, ...): it defines its entry points in
//   namespace bmm::BMM_SIMD_NS { ... }
// Each target's objects are partially linked into one object in which only the symbols naming the
// target's namespace stay global (its entry points, and member templates specialized for its Tag),
// so no inline function of Eigen, xsimd or the standard library compiled for one target can be
// chosen by the linker for another target's code.
// The public function, in a translation unit compiled for the baseline, declares the entry points
// of every compiled target with BMM_SIMD_DECLARE and forwards with BMM_SIMD_DISPATCH:
//   BMM_SIMD_DECLARE(double kernel(std::span<const double> x);)
//   double bmm::kernel(std::span<const double> x) { BMM_SIMD_DISPATCH(kernel(x)); }
// BMM_SIMD_HAVE_<TARGET> (0 or 1) say which targets this build compiled; the baseline (sse2 on
// x86-64, neon on aarch64) always is.
#include "bmm/kernels/simd_target.hpp"

#include <atomic>

#if !defined(BMM_SIMD_HAVE_SSE4) || !defined(BMM_SIMD_HAVE_AVX2) || !defined(BMM_SIMD_HAVE_AVX512)
#error "BMM_SIMD_HAVE_SSE4/AVX2/AVX512 come from cmake/SimdTargets.cmake"
#endif

namespace bmm::simd_dispatch {

/// The chosen target as an int, -1 until the first kernel call chooses it.
extern std::atomic<int> chosen;

/// Chooses the target (BMM_SIMD, else the widest supported), stores and returns it.
SimdTarget choose();

/// The target the kernels run with: one relaxed load after the first call.
inline SimdTarget active() {
  const int t = chosen.load(std::memory_order_relaxed);
  return t >= 0 ? static_cast<SimdTarget>(t) : choose();
}

}  // namespace bmm::simd_dispatch

#if defined(__x86_64__)
#define BMM_SIMD_BASELINE_NS simd_sse2
#elif defined(__aarch64__)
#define BMM_SIMD_BASELINE_NS simd_neon
#else
#error "bmm's SIMD kernels are built for x86-64 and aarch64"
#endif

#if BMM_SIMD_HAVE_SSE4
#define BMM_SIMD_DECLARE_SSE4(...) namespace bmm::simd_sse4 { __VA_ARGS__ }
#define BMM_SIMD_CASE_SSE4(...) case ::bmm::SimdTarget::sse4: return ::bmm::simd_sse4::__VA_ARGS__;
#define BMM_SIMD_TAGGED_CASE_SSE4(f, ...) case ::bmm::SimdTarget::sse4: return f<::bmm::simd_sse4::Tag>(__VA_ARGS__);
#define BMM_SIMD_EACH_SSE4(M) M(simd_sse4)
#else
#define BMM_SIMD_DECLARE_SSE4(...)
#define BMM_SIMD_CASE_SSE4(...)
#define BMM_SIMD_TAGGED_CASE_SSE4(f, ...)
#define BMM_SIMD_EACH_SSE4(M)
#endif
#if BMM_SIMD_HAVE_AVX2
#define BMM_SIMD_DECLARE_AVX2(...) namespace bmm::simd_avx2 { __VA_ARGS__ }
#define BMM_SIMD_CASE_AVX2(...) case ::bmm::SimdTarget::avx2: return ::bmm::simd_avx2::__VA_ARGS__;
#define BMM_SIMD_TAGGED_CASE_AVX2(f, ...) case ::bmm::SimdTarget::avx2: return f<::bmm::simd_avx2::Tag>(__VA_ARGS__);
#define BMM_SIMD_EACH_AVX2(M) M(simd_avx2)
#else
#define BMM_SIMD_DECLARE_AVX2(...)
#define BMM_SIMD_CASE_AVX2(...)
#define BMM_SIMD_TAGGED_CASE_AVX2(f, ...)
#define BMM_SIMD_EACH_AVX2(M)
#endif
#if BMM_SIMD_HAVE_AVX512
#define BMM_SIMD_DECLARE_AVX512(...) namespace bmm::simd_avx512 { __VA_ARGS__ }
#define BMM_SIMD_CASE_AVX512(...) case ::bmm::SimdTarget::avx512: return ::bmm::simd_avx512::__VA_ARGS__;
#define BMM_SIMD_TAGGED_CASE_AVX512(f, ...) case ::bmm::SimdTarget::avx512: return f<::bmm::simd_avx512::Tag>(__VA_ARGS__);
#define BMM_SIMD_EACH_AVX512(M) M(simd_avx512)
#else
#define BMM_SIMD_DECLARE_AVX512(...)
#define BMM_SIMD_CASE_AVX512(...)
#define BMM_SIMD_TAGGED_CASE_AVX512(f, ...)
#define BMM_SIMD_EACH_AVX512(M)
#endif

/// M(namespace) for the namespace of every compiled target (e.g. to declare the explicit
/// specializations of a class's member templates, one per target's Tag).
#define BMM_SIMD_FOR_EACH_NS(M) \
  M(BMM_SIMD_BASELINE_NS) BMM_SIMD_EACH_SSE4(M) BMM_SIMD_EACH_AVX2(M) BMM_SIMD_EACH_AVX512(M)

/// Declares the entry points `...` in the namespace of every compiled target (at global scope).
#define BMM_SIMD_DECLARE(...)                                           \
  namespace bmm::BMM_SIMD_BASELINE_NS { __VA_ARGS__ }                   \
  BMM_SIMD_DECLARE_SSE4(__VA_ARGS__)                                    \
  BMM_SIMD_DECLARE_AVX2(__VA_ARGS__)                                    \
  BMM_SIMD_DECLARE_AVX512(__VA_ARGS__)

/// `return <namespace of target>::call;` (the body of a forwarding function).
#define BMM_SIMD_DISPATCH_TO(target, ...)                               \
  switch (target) {                                                     \
    BMM_SIMD_CASE_AVX512(__VA_ARGS__)                                   \
    BMM_SIMD_CASE_AVX2(__VA_ARGS__)                                     \
    BMM_SIMD_CASE_SSE4(__VA_ARGS__)                                     \
    default: return ::bmm::BMM_SIMD_BASELINE_NS::__VA_ARGS__;           \
  }

/// `return <namespace of the active target>::call;`.
#define BMM_SIMD_DISPATCH(...) BMM_SIMD_DISPATCH_TO(::bmm::simd_dispatch::active(), __VA_ARGS__)

/// `return f<Tag>(args...);` with the active target's tag type (`struct Tag;` in each target's
/// namespace): for member function templates of a class whose SIMD work is compiled per target,
/// explicitly specialized for each target's Tag in its *_simd.cpp.
#define BMM_SIMD_DISPATCH_TAGGED(f, ...)                                \
  switch (::bmm::simd_dispatch::active()) {                             \
    BMM_SIMD_TAGGED_CASE_AVX512(f, __VA_ARGS__)                         \
    BMM_SIMD_TAGGED_CASE_AVX2(f, __VA_ARGS__)                           \
    BMM_SIMD_TAGGED_CASE_SSE4(f, __VA_ARGS__)                           \
    default: return f<::bmm::BMM_SIMD_BASELINE_NS::Tag>(__VA_ARGS__);   \
  }
