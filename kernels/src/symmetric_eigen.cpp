// The batch 4 x 4 symmetric eigenvalues forwarded to the SIMD target chosen at run time
// (symmetric_eigen_simd.cpp).
#include "bmm/kernels/symmetric_eigen.hpp"

#include "simd_dispatch.hpp"

BMM_SIMD_DECLARE(void eigenvalues_symmetric_4x4(const double* const*, std::size_t, double*);)

namespace bmm {

void eigenvalues_symmetric_4x4(const double* const* matrices, std::size_t count, double* eigenvalues) {
  BMM_SIMD_DISPATCH(eigenvalues_symmetric_4x4(matrices, count, eigenvalues))
}

}  // namespace bmm
