#pragma once
// Maximum-likelihood fit of a Bingham distribution.
//
// V = eigenvectors of the scatter matrix S = sum_n w_n x_n x_n^T / sum_n w_n (ascending eigenvalues,
// the largest gives the mode v4); K solves dlogF/dk_i(K) = m_i, i = 1..3, for the scatter eigenvalues
// m_i — the stationarity condition of the convex log-likelihood logF(K) - sum_i k_i m_i.
#include "bmm/kernels/soa.hpp"
#include "bmm/models/bingham.hpp"

#include <span>
#include <string>

namespace bmm {

struct FitOptions {
  /// Concentrations are clamped here when a scatter eigenvalue is (near) zero: all-identical
  /// samples give a Bingham this peaked instead of an infinite one.
  double min_kappa = -1e5;
  /// Newton stops when the largest relative moment residual |dlogF/dk_i - m_i| / m_i is below this
  /// (dlogF itself is accurate to ~1e-12 relative, so smaller values only cost iterations).
  double tolerance = 1e-11;
  int max_iterations = 100;

  /// Empty if valid, otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// K for scatter eigenvalues (m1, m2, m3) of the principal frame (m4 = 1 - m1 - m2 - m3 must be the
/// largest). Throws std::invalid_argument on eigenvalues outside [0, 1] or not summing below 1.
Eigen::Vector3d fit_concentrations(const Eigen::Vector3d& m, const FitOptions& options = {});

/// fit_concentrations, also returning log F(kappa) from the solve's last normalizer evaluation (what
/// a caller needing the maximized log-likelihood log F - sum k_i m_i would otherwise recompute).
struct ConcentrationFit {
  Eigen::Vector3d kappa;
  double log_F = 0;
};
ConcentrationFit fit_concentrations_with_log_normalizer(const Eigen::Vector3d& m, const FitOptions& options = {});

/// Fit to a symmetric, positive semi-definite 4x4 scatter matrix with unit trace.
Bingham fit_bingham(const Eigen::Matrix4d& scatter, const FitOptions& options = {});

/// Fit to quaternion samples (unit norm within 1e-6; sign-free), optionally weighted (weights >= 0,
/// any positive sum; empty span = equal weights).
Bingham fit_bingham(QuaternionSpan<double> samples, std::span<const double> weights = {},
                    const FitOptions& options = {});

/// Weighted scatter matrix sum_n w_n x_n x_n^T / sum_n w_n (validated as fit_bingham above).
Eigen::Matrix4d scatter_matrix(QuaternionSpan<double> samples, std::span<const double> weights = {});

}  // namespace bmm
