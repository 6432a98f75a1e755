#pragma once
// The Bingham normalization constant F(K) on S^3 and its derivatives (paper eq. 4).
//
//   F(z) = Int_{S^3} exp(sum_{i=1..4} z_i x_i^2) dS,   F(0) = 2 pi^2 (area of S^3 included),
//
// with z = (k1, k2, k3, 0), for every k_i in [kMinConcentration, 0], repeated values and zeros
// included, computed in log space (see normalizer_simd.cpp for the method). Measured accuracy: F within
// 2.3e-14 relative and dlogF within 1e-12 relative on the 30-digit reference grid (0 .. -5000) and
// against closed forms down to -1e12; Hessian entries within 2e-10 of the largest diagonal entry
// (off-diagonal entries of a peaked Bingham are tiny differences and carry that absolute error).
#include <Eigen/Core>

namespace bmm {

/// log F and its derivatives with respect to z = (k1, k2, k3, k4 = 0).
struct NormalizerDerivatives {
  double log_F = 0;            ///< log F(K)
  Eigen::Vector4d dlog_F;      ///< dlogF/dz_i = E[(v_i . x)^2]; sums to 1 (the 4th is for z4 = 0)
  Eigen::Matrix4d hess_log_F;  ///< d^2 logF / dz_i dz_j = Cov[(v_i . x)^2, (v_j . x)^2]; zero if not asked
};

/// log F(k1, k2, k3). Any order of the k_i; every k_i must be in [kMinConcentration, 0] (checked:
/// throws std::invalid_argument naming the offending value).
double log_normalizer(const Eigen::Vector3d& kappa);

/// log F, its gradient, and, if `with_hessian`, its Hessian, in the order the k_i were given.
NormalizerDerivatives log_normalizer_derivatives(const Eigen::Vector3d& kappa, bool with_hessian = false);

/// Most negative concentration accepted (an angular spread of ~1e-6 rad; the contour arithmetic
/// would overflow near -1e77). The accuracy contract above is tested down to here.
inline constexpr double kMinConcentration = -1e12;

}  // namespace bmm
