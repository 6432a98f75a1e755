#pragma once
// Runs the kernels with one SIMD target for a scope, then restores the one that was active.
#include "bmm/kernels/simd_target.hpp"

namespace bmm::test {

class ForcedSimdTarget {
 public:
  explicit ForcedSimdTarget(SimdTarget target) : previous_(simd_target()) { force_simd_target(target); }
  ~ForcedSimdTarget() { force_simd_target(previous_); }
  ForcedSimdTarget(const ForcedSimdTarget&) = delete;
  ForcedSimdTarget& operator=(const ForcedSimdTarget&) = delete;

 private:
  SimdTarget previous_;
};

}  // namespace bmm::test
