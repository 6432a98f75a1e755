// Runnalls' pair cost (eq. 14) and its lower bounds (derivations at the top of reduction.hpp), and
// the public merge_components / merge_cost on two weighted Binghams.
#include "runnalls_costs.hpp"

#include "bmm/engine/reduction.hpp"
#include "bmm/kernels/normalizer.hpp"
#include "format_number.hpp"
#include "reduction_support.hpp"
#include "runnalls_curvature.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace bmm {
namespace reduction_impl {

using detail::format_number;

/// Runnalls' cost (eq. 14) from the components' scatters and entropies:
///   w_a (phi - H_a) + w_b (phi - H_b),  phi = log F(K_ab) - sum_k k_ab,k m_ab,k,
/// K_ab the concentrations fitted to the eigenvalues m_ab of the merged scatter. Written as two
/// weighted differences rather than (w_a + w_b) phi - w_a H_a - w_b H_b so that a component of tiny
/// weight contributes a tiny cost instead of the rounding error of a large difference.
// Out of line, in a translation unit compiled for the baseline: the SIMD targets' reducers and
// merge_cost / merge_components round it alike (no target's fused multiply-adds).
Eigen::Matrix4d merged_scatter(double w_a, const Eigen::Matrix4d& S_a, double w_b, const Eigen::Matrix4d& S_b) {
  const double total = w_a + w_b;
  const Eigen::Matrix4d S = (w_a / total) * S_a + (w_b / total) * S_b;
  return 0.5 * (S + S.transpose());
}

PairCost pair_cost_from_eigenvalues(double w_a, double H_a, double w_b, double H_b, Eigen::Vector4d m,
                                    const FitOptions& fit) {
  if (!(w_a + w_b > 0)) return {};  // two zero weights: nothing to lose (zero weights are removed first)
  // The same eigenvalue normalization as fit_bingham: clamp rounding negatives, unit sum.
  m = m.cwiseMax(0.0);
  m /= m.sum();
  const ConcentrationFit solved = fit_concentrations_with_log_normalizer(m.head<3>(), fit);
  const Eigen::Vector3d& k = solved.kappa;
  const double phi = solved.log_F - k.dot(m.head<3>());
  const double cost = w_a * (phi - H_a) + w_b * (phi - H_b);
  return {cost > 0 ? cost : 0.0, k.minCoeff() <= fit.min_kappa};  // KL >= 0: a negative value is rounding
}

namespace {

PairCost pair_cost_detail(double w_a, const Eigen::Matrix4d& S_a, double H_a, double w_b, const Eigen::Matrix4d& S_b,
                          double H_b, const FitOptions& fit) {
  if (!(w_a + w_b > 0)) return {};
  return pair_cost_from_eigenvalues(w_a, H_a, w_b, H_b, symmetric_eigenvalues(merged_scatter(w_a, S_a, w_b, S_b)), fit);
}

double pair_cost(double w_a, const Eigen::Matrix4d& S_a, double H_a, double w_b, const Eigen::Matrix4d& S_b,
                 double H_b, const FitOptions& fit) {
  return pair_cost_detail(w_a, S_a, H_a, w_b, S_b, H_b, fit).cost;
}

void check_merge_weights(double w_i, double w_j) {
  for (const double w : {w_i, w_j})
    if (!(std::isfinite(w) && w >= 0))
      throw std::invalid_argument("merge: weight " + format_number(w) + " must be finite and >= 0");
  if (!(w_i + w_j > 0)) throw std::invalid_argument("merge: the two weights sum to zero; expected a positive sum");
}

}  // namespace

double jensen_shannon_from_eigenvalues(const ComponentView& i, const ComponentView& j, const Eigen::Vector4d& e) {
  const double W = i.w + j.w;
  if (!(W > 0)) return 0;
  const double p = i.w / W, q = j.w / W;
  const double h = (p > 0 ? -p * std::log(p) : 0.0) + (q > 0 ? -q * std::log(q) : 0.0);
  Eigen::Vector3d k = e.head<3>().array() - e[3];
  // Clamping up only raises F, hence BC: the bound stays valid.
  for (int r = 0; r < 3; ++r) k[r] = std::clamp(k[r], kMinConcentration, 0.0);
  const double log_bc = e[3] + log_normalizer(k) - 0.5 * (i.log_F + j.log_F);
  const double bc = std::min(1.0, std::exp(log_bc));
  const double bound = W * (h - 2 * std::numbers::ln2 * std::sqrt(p * q) * bc);
  return std::isfinite(bound) ? bound : 0.0;
}

namespace {

double jensen_shannon_bound(const ComponentView& i, const ComponentView& j) {
  return jensen_shannon_from_eigenvalues(i, j, symmetric_eigenvalues(0.5 * (i.A + j.A)));
}

}  // namespace

}  // namespace reduction_impl

using namespace reduction_impl;

Bingham merge_components(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j, const FitOptions& fit) {
  check_merge_weights(w_i, w_j);
  throw_if_invalid(fit.validate());
  return fit_bingham(merged_scatter(w_i, b_i.scatter(), w_j, b_j.scatter()), fit);
}

double merge_cost(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j, const FitOptions& fit) {
  check_merge_weights(w_i, w_j);
  throw_if_invalid(fit.validate());
  return pair_cost(w_i, b_i.scatter(), b_i.entropy(), w_j, b_j.scatter(), b_j.entropy(), fit);
}

namespace detail {
// For the tests (declared there): the bounds of the header on two weighted Binghams.
double runnalls_curvature_bound(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j) {
  double f_i[kCurvatureFields], f_j[kCurvatureFields], bound = 0;
  curvature_fields(w_i, b_i.scatter(), b_i.mode(), f_i, 1);
  curvature_fields(w_j, b_j.scatter(), b_j.mode(), f_j, 1);
  curvature_bounds(f_i, 1, f_j, 1, 1, &bound);  // the reducer's own kernel
  return bound;
}
double runnalls_jensen_shannon_bound(double w_i, const Bingham& b_i, double w_j, const Bingham& b_j) {
  const Eigen::Matrix4d S_i = b_i.scatter(), S_j = b_j.scatter(), A_i = b_i.parameter_matrix(), A_j = b_j.parameter_matrix();
  const Eigen::Vector4d u_i = b_i.mode(), u_j = b_j.mode();
  return jensen_shannon_bound({w_i, S_i, A_i, u_i, b_i.log_normalizer()}, {w_j, S_j, A_j, u_j, b_j.log_normalizer()});
}
Eigen::Vector4d symmetric_eigenvalues_4x4(const Eigen::Matrix4d& M) { return symmetric_eigenvalues(M); }
}  // namespace detail

}  // namespace bmm
