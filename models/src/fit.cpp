#include "bmm/models/fit.hpp"

#include "bmm/kernels/normalizer.hpp"
#include "format_number.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <string>
#include <stdexcept>

namespace bmm {
using detail::format_number;

std::string FitOptions::validate() const {
  if (!(std::isfinite(min_kappa) && min_kappa < 0))
    return "FitOptions: min_kappa = " + format_number(min_kappa) + " must be finite and < 0";
  if (min_kappa < kMinConcentration)
    return "FitOptions: min_kappa = " + format_number(min_kappa) + " is below the normalizer's range " +
           format_number(kMinConcentration, 3);
  if (!(tolerance > 0 && tolerance < 1)) return "FitOptions: tolerance = " + format_number(tolerance) + " must be in (0, 1)";
  if (max_iterations < 1) return "FitOptions: max_iterations must be >= 1";
  return {};
}

namespace {
/// x = A^-1 b for a symmetric 3 x 3 A by LDL^T without pivoting (straight-line code, run on every
/// Newton step; Eigen's pivoting LDLT is the fallback). The Hessian of log F is a covariance matrix, positive
/// definite; false (x unspecified) when a pivot is not positive, e.g. after cancellation in a nearly
/// singular Hessian: the caller then uses the pivoting LDLT.
bool solve_positive_definite(const Eigen::Matrix3d& A, const Eigen::Vector3d& b, Eigen::Vector3d& x) {
  const double d0 = A(0, 0);
  if (!(d0 > 0)) return false;
  const double l10 = A(1, 0) / d0, l20 = A(2, 0) / d0;
  const double d1 = A(1, 1) - l10 * A(1, 0);
  if (!(d1 > 0)) return false;
  const double l21 = (A(2, 1) - l20 * A(1, 0)) / d1;
  const double d2 = A(2, 2) - l20 * A(2, 0) - l21 * l21 * d1;
  if (!(d2 > 0)) return false;
  const double y0 = b[0], y1 = b[1] - l10 * y0, y2 = b[2] - l20 * y0 - l21 * y1;
  x[2] = y2 / d2;
  x[1] = y1 / d1 - l21 * x[2];
  x[0] = y0 / d0 - l10 * x[1] - l20 * x[2];
  return std::isfinite(x[0]) && std::isfinite(x[1]) && std::isfinite(x[2]);
}
}  // namespace

// Projected Newton on the convex objective phi(K) = log F(K) - sum_i k_i m_i over the box
// [min_kappa, 0]^3, whose gradient dlogF/dk - m vanishes at the maximum-likelihood K. The Hessian is
// the exact Cov[(v_i.x)^2, (v_j.x)^2] of the normalizer; a backtracking line search makes every step
// decrease phi, so it converges from any start; coordinates pinned at a bound by their gradient are
// held there (degenerate scatter: m_i -> 0 drives k_i to min_kappa).
ConcentrationFit fit_concentrations_with_log_normalizer(const Eigen::Vector3d& m, const FitOptions& options) {
  if (const std::string err = options.validate(); !err.empty()) throw std::invalid_argument(err);
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(m[i]) || m[i] < 0 || m[i] > 1)
      throw std::invalid_argument("fit: scatter eigenvalue m" + std::to_string(i + 1) + " = " + format_number(m[i]) +
                                  " must be in [0, 1]");
  }
  const double m4 = 1.0 - m.sum();
  if (m4 < m.maxCoeff() - 1e-12)
    throw std::invalid_argument("fit: the mode's eigenvalue m4 = 1 - m1 - m2 - m3 = " + format_number(m4) +
                                " must be the largest (got m = " + format_number(m[0]) + ", " + format_number(m[1]) + ", " +
                                format_number(m[2]) + ")");

  const double lo = options.min_kappa;
  auto clamp = [&](Eigen::Vector3d k) {
    for (int i = 0; i < 3; ++i) k[i] = std::clamp(k[i], lo, 0.0);
    return k;
  };

  // Start from the Gaussian limit m_i ~ -1/(2 k_i), shifted so that m_i = 1/4 starts at k_i = 0.
  Eigen::Vector3d k;
  for (int i = 0; i < 3; ++i) k[i] = m[i] > 0 ? 2.0 - 0.5 / m[i] : lo;
  k = clamp(k);

  // Largest relative moment residual over the free coordinates (the convergence measure).
  auto residual = [&](const NormalizerDerivatives& d, const std::array<bool, 3>& free) {
    double r = 0;
    for (int i = 0; i < 3; ++i)
      if (free[i]) r = std::max(r, std::abs(d.dlog_F[i] - m[i]) / std::max(m[i], d.dlog_F[i]));
    return r;
  };

  NormalizerDerivatives d = log_normalizer_derivatives(k, true);
  for (int it = 0; it < options.max_iterations; ++it) {
    const Eigen::Vector3d g = d.dlog_F.head<3>() - m;
    const Eigen::Matrix3d H = d.hess_log_F.topLeftCorner<3, 3>();

    // Active set: at a bound with the descent direction -g pointing out of the box.
    std::array<bool, 3> free{};
    for (int i = 0; i < 3; ++i) free[i] = !((k[i] <= lo && g[i] > 0) || (k[i] >= 0 && g[i] < 0));
    const double r0 = residual(d, free);
    if (r0 <= options.tolerance) return {k, d.log_F};

    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    {
      Eigen::Matrix3d Hf = Eigen::Matrix3d::Identity();
      Eigen::Vector3d gf = Eigen::Vector3d::Zero();
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          if (free[i] && free[j]) Hf(i, j) = H(i, j);
      for (int i = 0; i < 3; ++i)
        if (free[i]) gf[i] = g[i];
      if (!solve_positive_definite(Hf, gf, step)) step = Hf.ldlt().solve(gf);
      step = -step;
    }
    // Backtracking: accept a step that satisfies Armijo on phi, or that shrinks the moment residual.
    // Near the optimum phi changes by less than its own rounding (log F is accurate to ~1e-14), so
    // Armijo alone would stall there while Newton still converges quadratically in the residual.
    const double phi0 = d.log_F - k.dot(m);
    const double slope = g.dot(step);
    double t = 1.0;
    Eigen::Vector3d next = k;
    NormalizerDerivatives dn;
    for (int ls = 0; ls < 60; ++ls, t *= 0.5) {
      next = clamp(k + t * step);
      dn = log_normalizer_derivatives(next, true);
      if (dn.log_F - next.dot(m) <= phi0 + 1e-4 * t * slope || residual(dn, free) < r0) break;
    }
    if ((next - k).cwiseAbs().maxCoeff() <= 1e-15 * (1.0 + k.cwiseAbs().maxCoeff())) return {next, dn.log_F};
    k = next;
    d = dn;
  }
  throw std::runtime_error("fit: Newton did not converge in " + std::to_string(options.max_iterations) +
                           " iterations for m = " + format_number(m[0]) + ", " + format_number(m[1]) + ", " + format_number(m[2]));
}

Eigen::Vector3d fit_concentrations(const Eigen::Vector3d& m, const FitOptions& options) {
  return fit_concentrations_with_log_normalizer(m, options).kappa;
}

Bingham fit_bingham(const Eigen::Matrix4d& scatter, const FitOptions& options) {
  if (!scatter.allFinite()) throw std::invalid_argument("fit: scatter matrix has a NaN or infinite entry");
  const double asym = (scatter - scatter.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-9) throw std::invalid_argument("fit: scatter matrix is not symmetric (max |S - S^T| = " + format_number(asym) + ")");
  const double trace = scatter.trace();
  if (!(trace > 0)) throw std::invalid_argument("fit: scatter matrix has trace " + format_number(trace) + "; expected 1");
  if (std::abs(trace - 1.0) > 1e-6)
    throw std::invalid_argument("fit: scatter matrix has trace " + format_number(trace) + "; expected 1 (E[x x^T] of unit quaternions)");

  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(0.5 * (scatter + scatter.transpose()));
  Eigen::Vector4d e = eig.eigenvalues();  // ascending: the largest belongs to the mode v4
  if (e[0] < -1e-9) throw std::invalid_argument("fit: scatter matrix is not positive semi-definite (eigenvalue " + format_number(e[0]) + ")");
  e = e.cwiseMax(0.0);
  e /= e.sum();
  const Eigen::Vector3d k = fit_concentrations(e.head<3>(), options);
  return Bingham(k, eig.eigenvectors());
}

Eigen::Matrix4d scatter_matrix(QuaternionSpan<double> samples, std::span<const double> weights) {
  const std::size_t n = samples.size();
  if (n == 0) throw std::invalid_argument("fit: no samples");
  if (samples.x.size() != n || samples.y.size() != n || samples.z.size() != n)
    throw std::invalid_argument("fit: quaternion component arrays differ in length");
  if (!weights.empty() && weights.size() != n)
    throw std::invalid_argument("fit: " + std::to_string(weights.size()) + " weights for " + std::to_string(n) +
                                " samples");
  // Ten unique entries of sum w q q^T, accumulated in double.
  double s[10] = {};
  double total = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = samples.w[i], x = samples.x[i], y = samples.y[i], z = samples.z[i];
    if (!is_unit(Quaternion(w, x, y, z)))
      throw std::invalid_argument("fit: sample " + std::to_string(i) + " is not a unit quaternion (|q| = " +
                                  format_number(Quaternion(w, x, y, z).norm()) + ", expected within " +
                                  format_number(kUnitNormTolerance, 3) + " of 1)");
    const double c = weights.empty() ? 1.0 : weights[i];
    if (!std::isfinite(c) || c < 0)
      throw std::invalid_argument("fit: weight " + std::to_string(i) + " = " + format_number(c) + " must be finite and >= 0");
    total += c;
    s[0] += c * w * w;
    s[1] += c * w * x;
    s[2] += c * w * y;
    s[3] += c * w * z;
    s[4] += c * x * x;
    s[5] += c * x * y;
    s[6] += c * x * z;
    s[7] += c * y * y;
    s[8] += c * y * z;
    s[9] += c * z * z;
  }
  if (!(total > 0)) throw std::invalid_argument("fit: the weights sum to zero");
  Eigen::Matrix4d S;
  S << s[0], s[1], s[2], s[3], s[1], s[4], s[5], s[6], s[2], s[5], s[7], s[8], s[3], s[6], s[8], s[9];
  S /= total;
  return S;
}

Bingham fit_bingham(QuaternionSpan<double> samples, std::span<const double> weights, const FitOptions& options) {
  Eigen::Matrix4d S = scatter_matrix(samples, weights);
  S /= S.trace();  // exactly unit trace: the samples are unit only to within kUnitNormTolerance
  return fit_bingham(S, options);
}

}  // namespace bmm
