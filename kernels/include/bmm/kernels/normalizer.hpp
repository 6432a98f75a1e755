#pragma once
// The Bingham normalization constant F(K) on S^3 and its derivatives (paper eq. 4).
//
//   F(z) = Int_{S^3} exp(sum_{i=1..4} z_i x_i^2) dS,   F(0) = 2 pi^2 (area of S^3 included),
//
// with z = (k1, k2, k3, 0). Exact (to ~1e-15 relative, see normalizer.cpp for the method) for
// every k_i <= 0 from 0 down to -1e6, repeated values and zeros included; computed in log space.
#include <Eigen/Core>

namespace bmm {

/// log F and its derivatives with respect to z = (k1, k2, k3, k4 = 0).
struct NormalizerDerivatives {
  double log_F = 0;            ///< log F(K)
  Eigen::Vector4d dlog_F;      ///< dlogF/dz_i = E[(v_i . x)^2]; sums to 1 (the 4th is for z4 = 0)
  Eigen::Matrix4d hess_log_F;  ///< d^2 logF / dz_i dz_j = Cov[(v_i . x)^2, (v_j . x)^2]; zero if not asked
};

/// log F(k1, k2, k3). Any order of the k_i; every k_i must be finite and <= 0 (checked: throws
/// std::invalid_argument naming the offending value).
double log_normalizer(const Eigen::Vector3d& kappa);

/// log F, its gradient, and, if `with_hessian`, its Hessian, in the order the k_i were given.
NormalizerDerivatives log_normalizer_derivatives(const Eigen::Vector3d& kappa, bool with_hessian = false);

/// Most negative concentration for which the accuracy contract above is tested.
inline constexpr double kMinTestedConcentration = -1e6;

}  // namespace bmm
