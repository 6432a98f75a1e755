// The batch Bingham log-density forwarded to the SIMD target chosen at run time
// (bingham_kernel_simd.cpp).
#include "bmm/kernels/bingham_kernel.hpp"

#include "bingham_kernel_instances.hpp"

#include "simd_dispatch.hpp"

BMM_SIMD_DECLARE(
  template <class T>
  void bingham_log_density(const QuadraticFormCoefficients<T>&, std::type_identity_t<QuaternionSpan<T>>,
                           std::type_identity_t<std::span<T>>);
  template <class T>
  bool bingham_log_density_rows(const QuadraticFormCoefficients<T>&, const T*, std::type_identity_t<std::span<T>>);)

namespace bmm {

template <class T>
void bingham_log_density(const QuadraticFormCoefficients<T>& coefficients, std::type_identity_t<QuaternionSpan<T>> q,
                         std::type_identity_t<std::span<T>> out) {
  BMM_SIMD_DISPATCH(bingham_log_density<T>(coefficients, q, out))
}

template <class T>
bool bingham_log_density_rows(const QuadraticFormCoefficients<T>& coefficients, const T* rows,
                              std::type_identity_t<std::span<T>> out) {
  BMM_SIMD_DISPATCH(bingham_log_density_rows<T>(coefficients, rows, out))
}

BMM_INSTANTIATE_BINGHAM_KERNEL(float)
BMM_INSTANTIATE_BINGHAM_KERNEL(double)

}  // namespace bmm
