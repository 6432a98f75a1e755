#pragma once
// Private to bingham_kernel.cpp and bingham_kernel_simd.cpp: the explicit instantiations of the batch Bingham log-density
// (float and double), in the public functions' namespace and in each SIMD target's.
#define BMM_INSTANTIATE_BINGHAM_KERNEL(T)                                                                      \
  template void bingham_log_density<T>(const QuadraticFormCoefficients<T>&, std::type_identity_t<QuaternionSpan<T>>, \
                                       std::type_identity_t<std::span<T>>);                                    \
  template bool bingham_log_density_rows<T>(const QuadraticFormCoefficients<T>&, const T*,                    \
                                            std::type_identity_t<std::span<T>>);
