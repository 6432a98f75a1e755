#pragma once
// The instruction set the SIMD kernels run with, chosen at run time.
//
// The library compiles every SIMD kernel once per target of its architecture and picks one, once,
// on the first kernel call: the widest target the CPU supports, or the one the environment variable
// BMM_SIMD names (sse2|sse4|avx2|avx512 on x86-64, neon on aarch64; `scalar` means the baseline
// target, sse2 or neon: xsimd 8.1 has no scalar batch type). A BMM_SIMD the CPU cannot run, or that
// names no target, makes the first kernel call throw std::runtime_error naming the value and the
// targets available.
//   x86-64  sse2   the x86-64 baseline, 2 doubles a register
//           sse4   x86-64-v2 (SSE4.2, POPCNT), 2 doubles
//           avx2   x86-64-v3 (AVX2, FMA, BMI2), 4 doubles
//           avx512 x86-64-v4 (AVX-512 F/BW/CD/DQ/VL), 8 doubles
//   aarch64 neon   Advanced SIMD, 2 doubles
// Within one target results are bit-identical for a seed on any thread count; across targets they
// differ in rounding (fused multiply-adds, register widths of horizontal sums) and, through the
// accept/reject steps of the samplers, in which draws are kept (docs/simd-targets.md).
#include <string_view>
#include <vector>

namespace bmm {

/// A SIMD instruction set the kernels are compiled for, narrowest first.
enum class SimdTarget { sse2, sse4, avx2, avx512, neon };

/// "sse2", "sse4", "avx2", "avx512" or "neon".
std::string_view simd_target_name(SimdTarget target);

/// Lanes of a register of doubles in the kernels compiled for `target` (2, 2, 4, 8, 2), as that
/// target's code reports it. Throws std::invalid_argument if this build did not compile `target`.
int simd_double_lanes(SimdTarget target);

/// The targets this build compiled that the CPU it runs on supports, narrowest first.
std::vector<SimdTarget> simd_targets_supported();

/// The target the kernels run with (chosen on first use: BMM_SIMD, else the widest supported).
/// Throws std::runtime_error if BMM_SIMD is set to a value that names no supported target.
SimdTarget simd_target();

/// Makes the kernels run with `target` from now on: for tests and benchmarks that compare targets
/// in one process. Not to be called while another thread runs a kernel (that call may use either
/// target). Throws std::invalid_argument if `target` is not in simd_targets_supported().
void force_simd_target(SimdTarget target);

}  // namespace bmm
