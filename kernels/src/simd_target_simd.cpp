// What each SIMD target's code was compiled with (bmm::simd_double_lanes).
#include <xsimd/xsimd.hpp>

namespace bmm::BMM_SIMD_NS {

int register_doubles() { return static_cast<int>(xsimd::batch<double>::size); }

}  // namespace bmm::BMM_SIMD_NS
