// Run-time choice of the SIMD target (bmm/kernels/simd_target.hpp).
#include "bmm/kernels/simd_target.hpp"

#include "simd_dispatch.hpp"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <string>

BMM_SIMD_DECLARE(int register_doubles();)

namespace bmm {
namespace simd_dispatch {

std::atomic<int> chosen{-1};

namespace {

bool compiled(SimdTarget t) {
  switch (t) {
#if defined(__x86_64__)
    case SimdTarget::sse2: return true;
    case SimdTarget::sse4: return BMM_SIMD_HAVE_SSE4;
    case SimdTarget::avx2: return BMM_SIMD_HAVE_AVX2;
    case SimdTarget::avx512: return BMM_SIMD_HAVE_AVX512;
#else
    case SimdTarget::neon: return true;
#endif
    default: return false;
  }
}

// __builtin_cpu_supports checks the CPU's feature bits and that the OS saves the wider registers.
bool cpu_supports(SimdTarget t) {
#if defined(__x86_64__)
  __builtin_cpu_init();
  const bool v2 = __builtin_cpu_supports("sse4.2") && __builtin_cpu_supports("ssse3") &&
                  __builtin_cpu_supports("popcnt");
  const bool v3 = v2 && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                  __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
  const bool v4 = v3 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                  __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
                  __builtin_cpu_supports("avx512cd");
  switch (t) {
    case SimdTarget::sse2: return true;
    case SimdTarget::sse4: return v2;
    case SimdTarget::avx2: return v3;
    case SimdTarget::avx512: return v4;
    default: return false;
  }
#else
  return t == SimdTarget::neon;
#endif
}

constexpr SimdTarget kAll[] = {SimdTarget::sse2, SimdTarget::sse4, SimdTarget::avx2, SimdTarget::avx512,
                               SimdTarget::neon};

std::string supported_list() {
  std::string s;
  for (SimdTarget t : simd_targets_supported()) (s += s.empty() ? "" : "|") += simd_target_name(t);
  return s;
}

}  // namespace

SimdTarget choose() {
  const auto supported = simd_targets_supported();
  SimdTarget target = supported.back();
  if (const char* env = std::getenv("BMM_SIMD"); env != nullptr && *env != '\0') {
    const std::string_view name = env;
    const auto named = std::find_if(std::begin(kAll), std::end(kAll), [&](SimdTarget t) {
      return simd_target_name(t) == name;
    });
    if (name == "scalar") {
      target = supported.front();
    } else if (named == std::end(kAll) || std::find(supported.begin(), supported.end(), *named) == supported.end()) {
      throw std::runtime_error("BMM_SIMD=" + std::string(name) + ": " +
                               (named == std::end(kAll) ? "names no SIMD target"
                                                        : "is not supported by this CPU or not compiled in this build") +
                               "; expected one of " + supported_list() + " or scalar (the baseline)");
    } else {
      target = *named;
    }
  }
  chosen.store(static_cast<int>(target), std::memory_order_relaxed);
  return target;
}

}  // namespace simd_dispatch

std::string_view simd_target_name(SimdTarget target) {
  switch (target) {
    case SimdTarget::sse2: return "sse2";
    case SimdTarget::sse4: return "sse4";
    case SimdTarget::avx2: return "avx2";
    case SimdTarget::avx512: return "avx512";
    case SimdTarget::neon: return "neon";
  }
  return "unknown";
}

int simd_double_lanes(SimdTarget target) {
  if (!simd_dispatch::compiled(target))
    throw std::invalid_argument("simd_double_lanes: " + std::string(simd_target_name(target)) +
                                " is not compiled in this build");
  BMM_SIMD_DISPATCH_TO(target, register_doubles())
}

std::vector<SimdTarget> simd_targets_supported() {
  std::vector<SimdTarget> out;
  for (SimdTarget t : simd_dispatch::kAll)
    if (simd_dispatch::compiled(t) && simd_dispatch::cpu_supports(t)) out.push_back(t);
  return out;
}

SimdTarget simd_target() { return simd_dispatch::active(); }

void force_simd_target(SimdTarget target) {
  const auto supported = simd_targets_supported();
  if (std::find(supported.begin(), supported.end(), target) == supported.end())
    throw std::invalid_argument("force_simd_target: " + std::string(simd_target_name(target)) +
                                " is not supported by this CPU or not compiled in this build; expected one of " +
                                simd_dispatch::supported_list());
  simd_dispatch::chosen.store(static_cast<int>(target), std::memory_order_relaxed);
}

}  // namespace bmm
