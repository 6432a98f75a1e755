// The Bingham normalization constant forwarded to the SIMD target chosen at run time
// (normalizer_simd.cpp).
#include "bmm/kernels/normalizer.hpp"

#include "simd_dispatch.hpp"

BMM_SIMD_DECLARE(double log_normalizer(const Eigen::Vector3d&);
                 NormalizerDerivatives log_normalizer_derivatives(const Eigen::Vector3d&, bool);)

namespace bmm {

double log_normalizer(const Eigen::Vector3d& kappa) { BMM_SIMD_DISPATCH(log_normalizer(kappa)) }

NormalizerDerivatives log_normalizer_derivatives(const Eigen::Vector3d& kappa, bool with_hessian) {
  BMM_SIMD_DISPATCH(log_normalizer_derivatives(kappa, with_hessian))
}

}  // namespace bmm
