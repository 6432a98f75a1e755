#pragma once
// The Bingham distribution on S^3 in the paper's standard form (eq. 4):
//
//   B(x; K, V) = exp(sum_{i=1..3} k_i (v_i . x)^2) / F(K),   k1 <= k2 <= k3 <= 0 (k4 = 0 implied),
//
// V = [v1 v2 v3 v4] orthonormal with columns as (w, x, y, z) quaternions; v4 is the mode.
// Equivalently B(x) = exp(x^T A x) / F with A = V diag(k1, k2, k3, 0) V^T.
#include "bmm/kernels/quaternion.hpp"
#include "bmm/kernels/soa.hpp"

#include <Eigen/Core>

#include <span>

namespace bmm {

class Bingham {
 public:
  using Vector3 = Eigen::Vector3d;
  using Vector4 = Eigen::Vector4d;
  using Matrix4 = Eigen::Matrix4d;

  /// Tolerance on max |V^T V - I| accepted by the constructor; V is re-orthonormalized after.
  static constexpr double kOrthonormalityTolerance = 1e-6;

  /// The uniform distribution (K = 0, V = I).
  Bingham();
  /// Validates (finite, k_i <= 0, V orthonormal within the tolerance; throws std::invalid_argument
  /// saying what is wrong and what was expected) and sorts K ascending with V's columns.
  Bingham(const Vector3& kappa, const Matrix4& V);

  static Bingham uniform() { return Bingham(); }
  /// From any symmetric A: eigendecomposed and shifted so that the largest eigenvalue is 0
  /// (exp(x^T A x) and exp(x^T (A - c I) x) differ by a constant on S^3).
  static Bingham from_parameter_matrix(const Matrix4& A);

  const Vector3& kappa() const { return kappa_; }
  /// K = 0 exactly: the uniform distribution on S^3, whatever V.
  bool is_uniform() const { return kappa_.isZero(0.0); }
  const Matrix4& basis() const { return V_; }
  Vector4 mode() const { return V_.col(3); }
  Quaternion mode_quaternion() const { return Quaternion::from_wxyz(V_.col(3)); }

  /// log F(K), cached at construction.
  double log_normalizer() const { return log_F_; }
  /// m_i = E[(v_i . x)^2] = dlogF/dk_i for i = 1..4 (m4 = 1 - m1 - m2 - m3), cached.
  const Vector4& moments() const { return moments_; }
  /// Second moment (scatter) E[x x^T] = V diag(m) V^T.
  Matrix4 scatter() const;
  /// A = V diag(k1, k2, k3, 0) V^T.
  Matrix4 parameter_matrix() const;

  /// log B(x) for a unit quaternion x (w, x, y, z). Not validated: the hot-path form.
  double log_density(const Vector4& x) const;
  double log_density(const Quaternion& q) const { return log_density(q.wxyz()); }
  double density(const Vector4& x) const;
  double density(const Quaternion& q) const { return density(q.wxyz()); }

  /// out[i] = log B(q[i]) for many unit quaternions in SoA layout: the SIMD kernel of
  /// kernels/bingham_kernel.hpp (its contract: absolute error <= 4 eps_T (sum |A_ij| + |log F|)).
  /// Sizes must match (std::invalid_argument otherwise).
  void log_density(QuaternionSpan<float> q, std::span<float> out) const;
  void log_density(QuaternionSpan<double> q, std::span<double> out) const;

  /// Differential entropy w.r.t. the surface measure of S^3: H = log F - sum_i k_i m_i.
  double entropy() const;

 private:
  Vector3 kappa_;
  Matrix4 V_;
  double log_F_ = 0;
  Vector4 moments_;
};

/// KL(p || q) = log F_q - log F_p + trace((A_p - A_q) S_p), in nats (closed form).
double kl_divergence(const Bingham& p, const Bingham& q);

/// The normalized product of two Bingham densities and log Int B1 B2 dS.
struct BinghamProduct {
  Bingham product;
  double log_integral = 0;
};
/// Exact: A = A1 + A2 = W diag(c) W^T, K = c - max c, and
/// log Int B1 B2 = max c + log F(K) - log F1 - log F2.
/// Concentrations add, so a product (or a filter's chain of them) can go below kMinConcentration,
/// the normalizer's range: such a k_i is clamped to kMinConcentration (an angular spread of ~1e-6
/// rad, the resolution floor; the eigen solver's rounding puts even a product of a -1e12 Bingham with
/// the uniform a few ulps beyond it), and log Int uses the clamped F(K). Products within the range
/// are as before.
BinghamProduct multiply(const Bingham& a, const Bingham& b);

}  // namespace bmm
