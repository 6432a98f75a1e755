#pragma once
// Private to the Runnalls reducer: its pair cost (reduction.hpp, eq. 14) and the Jensen-Shannon
// lower bound on it, from the components' scatters, parameter matrices and entropies. The
// curvature bound, computed for every pair, is in runnalls_curvature.hpp.
#include "bmm/kernels/symmetric_eigen.hpp"
#include "bmm/models/fit.hpp"

#include <Eigen/Core>

namespace bmm::reduction_impl {

/// The merged scatter (w_a S_a + w_b S_b) / (w_a + w_b), symmetrized; the one expression both the
/// cost and the merge use, so a merge realizes exactly the moments its cost was computed for.
Eigen::Matrix4d merged_scatter(double w_a, const Eigen::Matrix4d& S_a, double w_b, const Eigen::Matrix4d& S_b);

/// The eigenvalues of one matrix, ascending (the kernel the reducer runs on batches of pairs: the
/// same bits alone as among others). Every eigenvalue the reducer and merge_cost use comes from
/// that kernel.
inline Eigen::Vector4d symmetric_eigenvalues(const Eigen::Matrix4d& M) {
  const double* p = M.data();
  Eigen::Vector4d e;
  eigenvalues_symmetric_4x4(&p, 1, e.data());
  return e;
}

struct PairCost {
  double cost = 0;
  bool clamped = false;  // the fit ended at min_kappa: Gibbs' bound phi >= G may be loose
};

/// Runnalls' cost (eq. 14) from the components' weights and entropies and the eigenvalues m of
/// their merged scatter (see the .cpp).
PairCost pair_cost_from_eigenvalues(double w_a, double H_a, double w_b, double H_b, Eigen::Vector4d m,
                                    const FitOptions& fit);

/// One side of a pair, as the bounds need it.
struct ComponentView {
  double w;
  const Eigen::Matrix4d& S;  // scatter
  const Eigen::Matrix4d& A;  // parameter matrix
  const Eigen::Vector4d& mode;
  double log_F;
};

/// The Jensen-Shannon lower bound of the header: W [h(pi) - 2 ln 2 sqrt(pi (1 - pi)) BC].
/// e: the eigenvalues of (A_i + A_j) / 2, ascending.
double jensen_shannon_from_eigenvalues(const ComponentView& i, const ComponentView& j, const Eigen::Vector4d& e);

}  // namespace bmm::reduction_impl
