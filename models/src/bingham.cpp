#include "bmm/models/bingham.hpp"

#include "bmm/kernels/bingham_kernel.hpp"
#include "bmm/kernels/normalizer.hpp"
#include "format_number.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <string>
#include <stdexcept>

namespace bmm {
namespace {

using detail::format_number;

// Closest orthogonal matrix V (V^T V)^{-1/2} to an almost orthonormal basis.
Eigen::Matrix4d orthonormalize(const Eigen::Matrix4d& V) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(V.transpose() * V);
  const Eigen::Vector4d inv_sqrt = eig.eigenvalues().cwiseSqrt().cwiseInverse();
  return V * eig.eigenvectors() * inv_sqrt.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace

Bingham::Bingham() : kappa_(Vector3::Zero()), V_(Matrix4::Identity()) {
  const NormalizerDerivatives d = log_normalizer_derivatives(kappa_);
  log_F_ = d.log_F;
  moments_ = d.dlog_F;
}

Bingham::Bingham(const Vector3& kappa, const Matrix4& V) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(kappa[i]))
      throw std::invalid_argument("Bingham: concentration k" + std::to_string(i + 1) + " is " +
                                  format_number(kappa[i]) + "; expected a finite number <= 0");
    if (kappa[i] > 0)
      throw std::invalid_argument("Bingham: concentration k" + std::to_string(i + 1) + " = " +
                                  format_number(kappa[i]) +
                                  " is positive; expected k <= 0 (k4 = 0 is the mode's)");
  }
  if (!V.allFinite()) throw std::invalid_argument("Bingham: basis V has a NaN or infinite entry");
  Eigen::Index worst_i = 0, worst_j = 0;
  const double err = (V.transpose() * V - Matrix4::Identity()).cwiseAbs().maxCoeff(&worst_i, &worst_j);
  if (err > kOrthonormalityTolerance) {
    const std::string what =
        worst_i == worst_j
            ? "column v" + std::to_string(worst_i + 1) + " has norm " + format_number(V.col(worst_i).norm())
            : "columns v" + std::to_string(std::min(worst_i, worst_j) + 1) + " and v" +
                  std::to_string(std::max(worst_i, worst_j) + 1) +
                  " have dot product " + format_number(V.col(worst_i).dot(V.col(worst_j)));
    throw std::invalid_argument("Bingham: basis V is not orthonormal: " + what + " (max |V^T V - I| = " +
                                format_number(err, 3) + ", expected <= " +
                                format_number(kOrthonormalityTolerance, 3) + ")");
  }
  // Polish only what needs it: the polar step is not a bit-exact fixed point, and an already
  // orthonormal basis (e.g. read back from JSON) must round-trip unchanged.
  const Matrix4 W = err > 1e-14 ? orthonormalize(V) : V;

  // Sort K ascending, carrying the columns along; v4 (the mode) stays last.
  std::array<int, 3> order{0, 1, 2};
  // A stable insertion sort of three (std::stable_sort would allocate a temporary buffer, and this
  // constructor runs on the filters' allocation-free step path).
  for (int i = 1; i < 3; ++i)
    for (int j = i; j > 0 && kappa[order[j]] < kappa[order[j - 1]]; --j) std::swap(order[j], order[j - 1]);
  for (int i = 0; i < 3; ++i) {
    kappa_[i] = kappa[order[i]];
    V_.col(i) = W.col(order[i]);
  }
  V_.col(3) = W.col(3);

  const NormalizerDerivatives d = log_normalizer_derivatives(kappa_);
  log_F_ = d.log_F;
  moments_ = d.dlog_F;
}

Bingham Bingham::from_parameter_matrix(const Matrix4& A) {
  if (!A.allFinite()) throw std::invalid_argument("Bingham: parameter matrix A has a NaN or infinite entry");
  const double asym = (A - A.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-9 * std::max(1.0, A.cwiseAbs().maxCoeff()))
    throw std::invalid_argument("Bingham: parameter matrix A is not symmetric (max |A - A^T| = " +
                                format_number(asym) + ")");
  Eigen::SelfAdjointEigenSolver<Matrix4> eig(0.5 * (A + A.transpose()));
  const Vector4 c = eig.eigenvalues();  // ascending
  return Bingham(Vector3(c[0] - c[3], c[1] - c[3], c[2] - c[3]), eig.eigenvectors());
}

Bingham::Matrix4 Bingham::scatter() const { return V_ * moments_.asDiagonal() * V_.transpose(); }

Bingham::Matrix4 Bingham::parameter_matrix() const {
  const Vector4 k(kappa_[0], kappa_[1], kappa_[2], 0.0);
  return V_ * k.asDiagonal() * V_.transpose();
}

double Bingham::log_density(const Vector4& x) const {
  double e = 0;
  for (int i = 0; i < 3; ++i) {
    const double p = V_.col(i).dot(x);
    e += kappa_[i] * p * p;
  }
  return e - log_F_;
}

void Bingham::log_density(QuaternionSpan<float> q, std::span<float> out) const {
  bingham_log_density(QuadraticFormCoefficients<float>::from_parameter_matrix(parameter_matrix(), log_F_), q, out);
}

void Bingham::log_density(QuaternionSpan<double> q, std::span<double> out) const {
  bingham_log_density(QuadraticFormCoefficients<double>::from_parameter_matrix(parameter_matrix(), log_F_), q, out);
}

double Bingham::density(const Vector4& x) const { return std::exp(log_density(x)); }

double Bingham::entropy() const { return log_F_ - kappa_.dot(moments_.head<3>()); }

double kl_divergence(const Bingham& p, const Bingham& q) {
  // trace(A_p S_p) = sum_i kp_i mp_i; trace(A_q S_p) = sum_i kq_i sum_j mp_j (vq_i . vp_j)^2.
  const Eigen::Matrix<double, 3, 4> overlap = (q.basis().leftCols<3>().transpose() * p.basis()).cwiseAbs2();  // 3x4
  const double tr_q = q.kappa().dot(overlap * p.moments());
  const double tr_p = p.kappa().dot(p.moments().head<3>());
  return q.log_normalizer() - p.log_normalizer() + tr_p - tr_q;
}

BinghamProduct multiply(const Bingham& a, const Bingham& b) {
  const Eigen::Matrix4d A = a.parameter_matrix() + b.parameter_matrix();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(0.5 * (A + A.transpose()));
  const Eigen::Vector4d c = eig.eigenvalues();  // ascending; c[3] is the shift
  // Concentrations beyond the normalizer's range saturate at it (see the header).
  const auto k = [&](int i) { return std::max(c[i] - c[3], kMinConcentration); };
  BinghamProduct out{Bingham(Eigen::Vector3d(k(0), k(1), k(2)), eig.eigenvectors()), 0.0};
  out.log_integral = c[3] + out.product.log_normalizer() - a.log_normalizer() - b.log_normalizer();
  return out;
}

}  // namespace bmm
