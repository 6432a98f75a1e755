// first_prefix_above forwarded to the SIMD target chosen at run time (prefix_search_simd.cpp).
#include "bmm/kernels/prefix_search.hpp"

#include "simd_dispatch.hpp"

BMM_SIMD_DECLARE(std::size_t first_prefix_above(const double*, std::size_t, std::size_t, double, double);)

namespace bmm {

std::size_t first_prefix_above(const double* prefix, std::size_t begin, std::size_t end, double base, double t) {
  BMM_SIMD_DISPATCH(first_prefix_above(prefix, begin, end, base, t))
}

}  // namespace bmm
