// The batch Bingham-mixture log-density forwarded to the SIMD target chosen at run time
// (mixture_kernel_simd.cpp).
#include "bmm/kernels/mixture_kernel.hpp"

#include "simd_dispatch.hpp"

BMM_SIMD_DECLARE(
  template <class T>
  void mixture_log_density(const MixtureCoefficientsView<T>&, std::type_identity_t<QuaternionSpan<T>>,
                           std::type_identity_t<std::span<T>>);
  void mixture_log_density_mixed(const MixtureCoefficientsView<float>&, QuaternionSpan<double>, std::span<double>);)

namespace bmm {

template <class T>
void mixture_log_density(const MixtureCoefficientsView<T>& coefficients, std::type_identity_t<QuaternionSpan<T>> q,
                         std::type_identity_t<std::span<T>> out) {
  BMM_SIMD_DISPATCH(mixture_log_density<T>(coefficients, q, out))
}

void mixture_log_density_mixed(const MixtureCoefficientsView<float>& coefficients, QuaternionSpan<double> q,
                               std::span<double> out) {
  BMM_SIMD_DISPATCH(mixture_log_density_mixed(coefficients, q, out))
}

template void mixture_log_density<float>(const MixtureCoefficientsView<float>&,
                                         std::type_identity_t<QuaternionSpan<float>>,
                                         std::type_identity_t<std::span<float>>);
template void mixture_log_density<double>(const MixtureCoefficientsView<double>&,
                                          std::type_identity_t<QuaternionSpan<double>>,
                                          std::type_identity_t<std::span<double>>);

}  // namespace bmm
