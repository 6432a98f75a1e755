// The weighted second moments forwarded to the SIMD target chosen at run time (moments_simd.cpp).
#include "bmm/kernels/moments.hpp"

#include "simd_dispatch.hpp"

BMM_SIMD_DECLARE(void accumulate_second_moments(QuaternionSpan<double>, const double*, SecondMomentSums&);)

namespace bmm {

void accumulate_second_moments(QuaternionSpan<double> q, const double* f, SecondMomentSums& m) {
  BMM_SIMD_DISPATCH(accumulate_second_moments(q, f, m))
}

}  // namespace bmm
